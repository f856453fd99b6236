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
    node_class: str = ""  # "module:Class" of the node, for the graph container


#: Scenario section name -> node kind.  The section name is also the ROS node name.
NODE_KINDS = {
    "road": NodeKind("road_profile", "road_node", "source", ROAD_MODELS, node_class="road_profile.road_node:RoadNode"),
    "plant": NodeKind("suspension_plant", "plant_node", "pacer", PLANT_MODELS,
                      node_class="suspension_plant.plant_node:PlantNode"),
    "damper": NodeKind("mr_damper_model", "mr_damper_node", "element", DAMPER_MODELS, DAMPER_NODE_PARAMS,
                       node_class="mr_damper_model.damper_node:DamperNode"),
    "controller": NodeKind("mr_controllers", "controller_node", "element", CONTROLLER_MODELS,
                           node_class="mr_controllers.controller_node:ControllerNode"),
    "drop_test": NodeKind("landing_impact", "drop_test_node", "pacer", DROP_MODELS,
                          node_class="landing_impact.drop_test_node:DropTestNode"),
    "strut": NodeKind("mr_damper_model", "strut_node", "element", STRUT_MODELS,
                      node_class="mr_damper_model.strut_node:StrutNode"),
    "strut_controller": NodeKind("mr_controllers", "yield_controller_node", "element", YIELD_MODELS,
                                 node_class="mr_controllers.yield_controller_node:YieldControllerNode"),
}

#: Drop-in replacements: (section, "package/executable") -> the node kind that executable is.
#: The HILS bridge has the damper node's topics and parameters (DESIGN 3), so a scenario swaps
#: the simulated damper for the rig with one line, ``graph.nodes.damper``.
ALTERNATIVES = {
    ("damper", "hils_bridge/hils_bridge_node"): NodeKind("hils_bridge", "hils_bridge_node", "element", BRIDGE_MODELS,
                                                          BRIDGE_NODE_PARAMS, lifecycle=True,
                                                          node_class="hils_bridge.bridge_node:HilsBridgeNode"),
}
