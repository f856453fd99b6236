"""Blocks of the damper node and of the shock strut node, and the damper node's parameters.

Registry convention (the same in every package's ``models.py``; :mod:`mr_bringup.registry` reads it):

* ``MODELS: dict[str, dict[str, type[Block]]]`` -- node kind (the scenario section and ROS node name of
  :data:`mr_bringup.registry.NODE_KINDS`, or the section a drop-in of ``ALTERNATIVES`` replaces) ->
  {value of the node's ``model`` parameter -> block class}; a kind's first model is its default.
* ``NODE_PARAMS: dict[str, tuple[ParamSpec, ...]]`` -- node kind -> node-level parameters (those of the
  node, not of its block); kinds without any are omitted.
"""

from mr_core.block import Block, ParamSpec
from mr_core.watchdog import WATCHDOG_PARAMS
from mr_damper_model.carrera_damper import CarreraDamper
from mr_damper_model.dynamic_damper import MRDamper
from mr_damper_model.ideal_actuator import IdealActuator
from mr_damper_model.oleo_strut import OleoStrut
from mr_damper_model.valve_field import ValveField
from mr_damper_model.viscous_damper import ViscousDamper

MODELS: dict[str, dict[str, type[Block]]] = {
    "damper": {"mr_dynamic": MRDamper, "mr_carrera": CarreraDamper, "viscous": ViscousDamper,
               "ideal_actuator": IdealActuator},
    "strut": {"oleo_strut": OleoStrut},
    "valve_field": {"carlson": ValveField},
}

#: The damper node's command watchdog (realtime mode, DESIGN 7).
NODE_PARAMS: dict[str, tuple[ParamSpec, ...]] = {"damper": WATCHDOG_PARAMS}
