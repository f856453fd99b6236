"""Landing-impact plant blocks the drop-test node can run (its ``model`` parameter).

Registry convention (the same in every package's ``models.py``; :mod:`mr_bringup.registry` reads it):

* ``MODELS: dict[str, dict[str, type[Block]]]`` -- node kind (the scenario section and ROS node name of
  :data:`mr_bringup.registry.NODE_KINDS`, or the section a drop-in of ``ALTERNATIVES`` replaces) ->
  {value of the node's ``model`` parameter -> block class}; a kind's first model is its default.
* ``NODE_PARAMS: dict[str, tuple[ParamSpec, ...]]`` -- node kind -> node-level parameters (those of the
  node, not of its block); kinds without any are omitted.
"""

from landing_impact.drop_test import DropTest
from landing_impact.test_machine import TestMachine
from mr_core.block import Block, ParamSpec

MODELS: dict[str, dict[str, type[Block]]] = {"drop_test": {"drop_test": DropTest},
                                              "test_machine": {"instron": TestMachine}}

NODE_PARAMS: dict[str, tuple[ParamSpec, ...]] = {}
