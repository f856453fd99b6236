"""Blocks of the sensor node and of the state estimator node (their ``model`` parameter).

Registry convention (the same in every package's ``models.py``; :mod:`mr_bringup.registry` reads it):

* ``MODELS: dict[str, dict[str, type[Block]]]`` -- node kind (the scenario section and ROS node name of
  :data:`mr_bringup.registry.NODE_KINDS`, or the section a drop-in of ``ALTERNATIVES`` replaces) ->
  {value of the node's ``model`` parameter -> block class}; a kind's first model is its default.
* ``NODE_PARAMS: dict[str, tuple[ParamSpec, ...]]`` -- node kind -> node-level parameters (those of the
  node, not of its block); kinds without any are omitted.
"""

from mr_core.block import Block, ParamSpec
from mr_estimation.estimators import FilteredIntegration, QuarterCarKalman
from mr_estimation.sensors import SensorSuite

MODELS: dict[str, dict[str, type[Block]]] = {
    "sensors": {"mems_and_travel": SensorSuite},
    "estimator": {"kalman": QuarterCarKalman, "filtered_integration": FilteredIntegration},
}

NODE_PARAMS: dict[str, tuple[ParamSpec, ...]] = {}
