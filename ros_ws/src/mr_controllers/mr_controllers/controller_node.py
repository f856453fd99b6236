"""Controller node: velocities and damper force in, current command and force demand out.

Gains and the strategy can be changed while running::

    ros2 param set /controller I_max 0.5

Where a state estimator feeds it (``graph.remap`` of the velocities to ``estimator/*``, and its
``estimator/sensor_fault``), a reported sensor fault makes the block command ``fallback_current``; the node
reports the fallback as a run event and on ``/diagnostics`` (WARN) for as long as it lasts.
"""

from diagnostic_msgs.msg import DiagnosticStatus

from mr_controllers import models
from mr_controllers.controller import FAULT
from mr_core.topics import SENSOR_FAULTS
from mr_runtime.host import run
from mr_runtime.node_runtime import BlockNode


class ControllerNode(BlockNode):
    MODELS = models.MODELS["controller"]

    def __init__(self, name: str, bus=None, **kwargs) -> None:
        self.fallback = ""  # the sensor fault the controller falls back for ("": none)
        super().__init__(name, bus, **kwargs)

    def filter_inputs(self, values: dict) -> dict:
        """Watch the estimator's sensor-fault code: an event when the fallback starts and when it ends."""
        code = int(values.get(FAULT, 0.0))
        fault = SENSOR_FAULTS[code] if 0 < code < len(SENSOR_FAULTS) else "unknown" if code else ""
        if fault != self.fallback:
            self.fallback = fault
            current = self.block.params["fallback_current"] if self.block is not None else 0.0
            if fault:
                self.emit_event("fallback", f"estimator reports a {fault} sensor at step {self.k}: commanding the "
                                f"fallback current {current} A", DiagnosticStatus.ERROR)
            else:
                self.emit_event("recovered", f"estimator reports plausible sensors again at step {self.k}")
        return values

    def health(self) -> tuple[int, str]:
        level, message = super().health()
        if self.fallback and level < DiagnosticStatus.ERROR:
            return DiagnosticStatus.WARN, f"sensor fault ({self.fallback}): fallback current " \
                f"{self.block.params['fallback_current']} A"
        return level, message


def main(args=None):
    raise SystemExit(run(ControllerNode, "controller", args))
