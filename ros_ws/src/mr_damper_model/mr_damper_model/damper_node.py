"""MR damper node: damper motion and current command in, damper force out.

In realtime mode a watchdog applies ``failsafe_current`` when the current command is older than
``watchdog.period_s`` (DESIGN 7; its age is the time since its source stamped it, so a command
that waited in a queue is judged by its true age), reports it on ``/mrs/events``, and returns to
the commanded current as soon as fresh commands arrive again.
"""

from diagnostic_msgs.msg import DiagnosticStatus

from mr_core.watchdog import CommandWatchdog
from mr_damper_model import models
from mr_runtime.host import run
from mr_runtime.node_runtime import BlockNode

CURRENT = "damper/current_cmd"


class DamperNode(BlockNode):
    MODELS = models.MODELS["damper"]
    EXTRA_PARAMS = models.NODE_PARAMS["damper"]
    SUPERVISED = (CURRENT,)  # the watchdog's

    def __init__(self, name, **kwargs):
        super().__init__(name, **kwargs)
        self.watchdog = CommandWatchdog(CURRENT, self.extra["watchdog.period_s"], self.extra["failsafe_current"])

    def filter_inputs(self, values):
        if self.mode != "realtime" or CURRENT not in values:
            return values
        if self.watchdog.check(self.input_age(CURRENT), self.emit_event):
            values[CURRENT] = self.watchdog.failsafe
        return values

    def health(self):
        level, message = super().health()
        warning = self.watchdog.warning()
        return (max(level, DiagnosticStatus.WARN), warning) if warning and not self.error else (level, message)

    def diagnostic_values(self):
        return {**super().diagnostic_values(), **self.watchdog.diagnostics()}

    def summary(self):
        return {**super().summary(), "watchdog": self.watchdog.diagnostics()}


def main(args=None):
    raise SystemExit(run(DamperNode, "damper", args))
