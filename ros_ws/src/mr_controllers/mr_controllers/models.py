"""Controller blocks of the controller node and of the landing gear's yield controller node.

Registry convention (the same in every package's ``models.py``; :mod:`mr_bringup.registry` reads it):

* ``MODELS: dict[str, dict[str, type[Block]]]`` -- node kind (the scenario section and ROS node name of
  :data:`mr_bringup.registry.NODE_KINDS`, or the section a drop-in of ``ALTERNATIVES`` replaces) ->
  {value of the node's ``model`` parameter -> block class}; a kind's first model is its default.
* ``NODE_PARAMS: dict[str, tuple[ParamSpec, ...]]`` -- node kind -> node-level parameters (those of the
  node, not of its block); kinds without any are omitted.
"""

from mr_controllers.controller import Controller
from mr_controllers.yield_stress import YieldStressController
from mr_core.block import Block, ParamSpec

MODELS: dict[str, dict[str, type[Block]]] = {
    "controller": {"semi_active": Controller},
    # the landing gear's yield-stress controllers (yield_controller_node)
    "strut_controller": {"open_loop": YieldStressController},
}

NODE_PARAMS: dict[str, tuple[ParamSpec, ...]] = {}
