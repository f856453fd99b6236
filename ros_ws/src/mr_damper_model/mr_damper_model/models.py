"""Damper blocks the damper node can run (its ``model`` parameter) and its node parameters."""

from mr_core.watchdog import WATCHDOG_PARAMS
from mr_damper_model.dynamic_damper import MRDamper
from mr_damper_model.ideal_actuator import IdealActuator
from mr_damper_model.oleo_strut import OleoStrut
from mr_damper_model.viscous_damper import ViscousDamper

MODELS = {"mr_dynamic": MRDamper, "viscous": ViscousDamper, "ideal_actuator": IdealActuator}

#: Shock strut blocks the strut node can run.
STRUT_MODELS = {"oleo_strut": OleoStrut}

#: Node parameters of the damper node: its command watchdog (realtime mode, DESIGN 7).
NODE_PARAMS = WATCHDOG_PARAMS
