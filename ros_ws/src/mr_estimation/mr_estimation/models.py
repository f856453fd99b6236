"""Blocks of the sensor node and of the state estimator node (registry convention: see
:mod:`mr_controllers.models`)."""

from mr_core.block import Block, ParamSpec
from mr_estimation.estimators import FilteredIntegration, QuarterCarKalman
from mr_estimation.sensors import SensorSuite

MODELS: dict[str, dict[str, type[Block]]] = {
    "sensors": {"mems_and_travel": SensorSuite},
    "estimator": {"kalman": QuarterCarKalman, "filtered_integration": FilteredIntegration},
}

NODE_PARAMS: dict[str, tuple[ParamSpec, ...]] = {}
