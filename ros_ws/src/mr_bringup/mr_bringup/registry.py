"""The node kinds a scenario can contain: package, executable, clock role and block models."""

from __future__ import annotations

from dataclasses import dataclass

from hils_bridge.models import MODELS as BRIDGE_MODELS
from hils_bridge.models import NODE_PARAMS as BRIDGE_NODE_PARAMS
from landing_impact.models import MODELS as DROP_MODELS
from mr_controllers.models import MODELS as CONTROLLER_MODELS
from mr_controllers.models import YIELD_MODELS
from mr_core.block import Block, ParamSpec
from mr_damper_model.models import MODELS as DAMPER_MODELS
from mr_damper_model.models import NODE_PARAMS as DAMPER_NODE_PARAMS
from mr_damper_model.models import STRUT_MODELS
from road_profile.models import MODELS as ROAD_MODELS
from suspension_plant.models import MODELS as PLANT_MODELS


@dataclass(frozen=True)
class NodeKind:
    package: str
    executable: str
    role: str  # "source" (fires on /clock), "pacer" (publishes /clock), "element"
    models: dict[str, type[Block]]
    node_params: tuple[ParamSpec, ...] = ()
    lifecycle: bool = False  # a managed node: the runner starts it with autostart


#: Scenario section name -> node kind.  The section name is also the ROS node name.
NODE_KINDS = {
    "road": NodeKind("road_profile", "road_node", "source", ROAD_MODELS),
    "plant": NodeKind("suspension_plant", "plant_node", "pacer", PLANT_MODELS),
    "damper": NodeKind("mr_damper_model", "mr_damper_node", "element", DAMPER_MODELS, DAMPER_NODE_PARAMS),
    "controller": NodeKind("mr_controllers", "controller_node", "element", CONTROLLER_MODELS),
    "drop_test": NodeKind("landing_impact", "drop_test_node", "pacer", DROP_MODELS),
    "strut": NodeKind("mr_damper_model", "strut_node", "element", STRUT_MODELS),
    "strut_controller": NodeKind("mr_controllers", "yield_controller_node", "element", YIELD_MODELS),
}

#: Drop-in replacements: (section, "package/executable") -> the node kind that executable is.
#: The HILS bridge has the damper node's topics and parameters (DESIGN 3), so a scenario swaps
#: the simulated damper for the rig with one line, ``graph.nodes.damper``.
ALTERNATIVES = {
    ("damper", "hils_bridge/hils_bridge_node"): NodeKind("hils_bridge", "hils_bridge_node", "element", BRIDGE_MODELS,
                                                          BRIDGE_NODE_PARAMS, lifecycle=True),
}
