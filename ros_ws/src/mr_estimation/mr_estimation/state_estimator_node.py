"""State estimator node: the sensors' readings and the damper force in, the controller's velocities out.

``estimator/body_velocity``, ``estimator/wheel_velocity`` and ``estimator/damper_velocity`` (std_msgs/Float64)
from ``sensors/body_imu`` and ``sensors/suspension_travel``, by the quarter-car Kalman filter (``model: kalman``,
the damper force as known input) or the ECU's filtered integration (``model: filtered_integration``); a scenario
remaps the controller's inputs to them (``graph.remap``), so the plant's true states stay on their own topics.

The block checks the accelerometer's plausibility (stuck, saturated, dropped out) and publishes the fault's
code on ``estimator/sensor_fault``, on which the controller falls back to its passive current.  In realtime a
sensor that stops publishing is a dropout too: once ``sensors/body_imu`` is older than ``realtime.stale_s`` the
node steps the block with the interface's no-data reading (0, as a dead sensor reads), so the same check reports
it and the controller falls back (an element node otherwise steps only when its first input arrives).  The node
reports a detected fault as a run event and on ``/diagnostics`` (ERROR, with the fault and the time it was
detected)::

    ros2 run mr_estimation state_estimator --ros-args -p model:=filtered_integration
"""

from diagnostic_msgs.msg import DiagnosticStatus

from mr_estimation import models
from mr_estimation.estimators import INPUTS
from mr_runtime.host import run
from mr_runtime.node_runtime import BlockNode

IMU = INPUTS[0]  # sensors/body_imu


class StateEstimatorNode(BlockNode):
    MODELS = models.MODELS["estimator"]

    def __init__(self, name: str, bus=None, **kwargs) -> None:
        self.reported = "none"  # the fault last reported
        super().__init__(name, bus, **kwargs)

    def step_block(self, inputs: dict) -> dict | None:
        out = super().step_block(inputs)
        fault = self.fault()
        if fault != self.reported:
            self.reported = fault
            if fault != "none":
                self.emit_event("sensor_fault", f"accelerometer {fault} (detected at t = "
                                f"{float(self.block.fault_time[0]):.3f} s): estimates withheld, the controller "
                                "falls back to its passive current", DiagnosticStatus.ERROR)
        return out

    def _check_stale(self) -> None:
        super()._check_stale()
        if IMU in self.stale_inputs and self.running and self.reported == "none":
            self._step({**self.held, IMU: 0.0}, self.k)  # a silent sensor reads as a dead one: a dropout

    def fault(self) -> str:
        """The block's detected sensor fault ("none" while the sensors are plausible)."""
        return self.block.fault_name[0] if self.block is not None else "none"

    def health(self) -> tuple[int, str]:
        level, message = super().health()
        if self.reported != "none":
            return DiagnosticStatus.ERROR, f"sensor fault: accelerometer {self.reported} since t = " \
                f"{float(self.block.fault_time[0]):.3f} s"
        return level, message

    def diagnostic_values(self) -> dict:
        return {**super().diagnostic_values(), "sensor_fault": self.fault()}


def main(args=None):
    raise SystemExit(run(StateEstimatorNode, "estimator", args))
