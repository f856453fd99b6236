"""The node kinds a scenario can contain: package, executable, clock role and block models."""

from __future__ import annotations

from dataclasses import dataclass

from hils_bridge import models as hils_bridge_models
from landing_impact import models as landing_impact_models
from mr_controllers import models as mr_controllers_models
from mr_core.block import Block, ParamSpec
from mr_damper_model import models as mr_damper_model_models
from mr_estimation import models as mr_estimation_models
from road_profile import models as road_profile_models
from suspension_plant import models as suspension_plant_models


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
    "road": NodeKind("road_profile", "road_node", "source", road_profile_models.MODELS["road"],
                     node_class="road_profile.road_node:RoadNode"),
    "plant": NodeKind("suspension_plant", "plant_node", "pacer", suspension_plant_models.MODELS["plant"],
                      node_class="suspension_plant.plant_node:PlantNode"),
    "damper": NodeKind("mr_damper_model", "mr_damper_node", "element", mr_damper_model_models.MODELS["damper"],
                       mr_damper_model_models.NODE_PARAMS["damper"],
                       node_class="mr_damper_model.damper_node:DamperNode"),
    "controller": NodeKind("mr_controllers", "controller_node", "element", mr_controllers_models.MODELS["controller"],
                           node_class="mr_controllers.controller_node:ControllerNode"),
    "sensors": NodeKind("mr_estimation", "sensor_node", "element", mr_estimation_models.MODELS["sensors"],
                        node_class="mr_estimation.sensor_node:SensorNode"),
    "estimator": NodeKind("mr_estimation", "state_estimator", "element", mr_estimation_models.MODELS["estimator"],
                          node_class="mr_estimation.state_estimator_node:StateEstimatorNode"),
    "drop_test": NodeKind("landing_impact", "drop_test_node", "pacer", landing_impact_models.MODELS["drop_test"],
                          node_class="landing_impact.drop_test_node:DropTestNode"),
    "strut": NodeKind("mr_damper_model", "strut_node", "element", mr_damper_model_models.MODELS["strut"],
                      node_class="mr_damper_model.strut_node:StrutNode"),
    "test_machine": NodeKind("landing_impact", "test_machine_node", "pacer",
                             landing_impact_models.MODELS["test_machine"],
                             node_class="landing_impact.test_machine_node:TestMachineNode"),
    "valve_field": NodeKind("mr_damper_model", "valve_field_node", "element",
                            mr_damper_model_models.MODELS["valve_field"],
                            node_class="mr_damper_model.valve_field_node:ValveFieldNode"),
    "strut_controller": NodeKind("mr_controllers", "yield_controller_node", "element",
                                 mr_controllers_models.MODELS["strut_controller"],
                                 node_class="mr_controllers.yield_controller_node:YieldControllerNode"),
}

#: Drop-in replacements: (section, "package/executable") -> the node kind that executable is.
#: The HILS bridge has the damper node's topics and parameters (DESIGN 3), so a scenario swaps
#: the simulated damper for the rig with one line, ``graph.nodes.damper``.
ALTERNATIVES = {
    ("damper", "hils_bridge/hils_bridge_node"): NodeKind("hils_bridge", "hils_bridge_node", "element",
                                                          hils_bridge_models.MODELS["damper"],
                                                          hils_bridge_models.NODE_PARAMS["damper"], lifecycle=True,
                                                          node_class="hils_bridge.bridge_node:HilsBridgeNode"),
}
