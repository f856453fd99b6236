"""Plant blocks the plant node can run (its ``model`` parameter).

Registry convention (the same in every package's ``models.py``; :mod:`mr_bringup.registry` reads it):

* ``MODELS: dict[str, dict[str, type[Block]]]`` -- node kind (the scenario section and ROS node name of
  :data:`mr_bringup.registry.NODE_KINDS`, or the section a drop-in of ``ALTERNATIVES`` replaces) ->
  {value of the node's ``model`` parameter -> block class}; a kind's first model is its default.
* ``NODE_PARAMS: dict[str, tuple[ParamSpec, ...]]`` -- node kind -> node-level parameters (those of the
  node, not of its block); kinds without any are omitted.
"""

from mr_core.block import Block, ParamSpec
from suspension_plant.displacement_rig import DisplacementRig
from suspension_plant.mass_isolator import MassIsolator, MassIsolatorCh6
from suspension_plant.quarter_car import QuarterCar, QuarterCarCh6

MODELS: dict[str, dict[str, type[Block]]] = {
    "plant": {"quarter_car": QuarterCar, "quarter_car_ch6": QuarterCarCh6, "mass_isolator": MassIsolator,
              "mass_isolator_ch6": MassIsolatorCh6, "displacement_rig": DisplacementRig},
}

NODE_PARAMS: dict[str, tuple[ParamSpec, ...]] = {}
