"""HILS bridge node: the damper node's topics (DESIGN 3) over real actuator I/O (thesis ch. 6).

A managed (lifecycle) node, so ``ros2 lifecycle set /damper configure`` and any lifecycle
manager drive it through the standard services (``~/change_state``, ``~/get_state``, ...):

unconfigured --configure--> inactive
    loads the calibration, builds the signal chain (:mod:`hils_bridge.chain`) and opens the
    I/O backend: ``sim`` (the simulated servo-hydraulic rig, in-process) or ``udp`` (the
    protocol of PROTOCOL.md to a real-time target, bound to ``udp.bind``, peer ``udp.peer``).
inactive --activate--> active
    starts I/O: the lockstep or realtime exchange of the damper node (DESIGN 4).
active --deactivate--> inactive
    stops stepping and commands the rig's safe state (hold position, fail-safe current).
inactive --cleanup--> unconfigured, any --shutdown--> finalized
    safe state, then the backend is closed.

A fault while active (the rig stops answering, an I/O error) puts the rig in its safe state and
reports why on the log and ``/diagnostics``; in lockstep it aborts the run (exit 2), in realtime
the node deactivates.  In realtime a watchdog applies ``failsafe_current`` when
``damper/current_cmd`` is older than ``watchdog.period_s`` and, when no exchange at all happens
for that long, holds the rig in its safe state.  ``~/emergency_stop`` (std_srvs/Trigger)
latches the safe state and the rig's ESTOP until deactivate + activate.  ``autostart: true``
configures and activates at start-up (the graph runner sets it).
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.lifecycle import LifecycleNodeMixin, LifecycleState, TransitionCallbackReturn
from std_srvs.srv import Trigger

from hils_bridge import models
from hils_bridge.backends import BackendError, UdpBackend
from hils_bridge.calibration import CalibrationError
from hils_bridge.protocol import load_key
from mr_core.block import ParameterError
from mr_core.watchdog import CommandWatchdog
from mr_runtime.host import run
from mr_runtime.node_runtime import BlockNode, SetupError

CURRENT = "damper/current_cmd"

class HilsBridgeNode(LifecycleNodeMixin, BlockNode):
    MODELS = models.MODELS["damper"]  # a drop-in for the damper node
    EXTRA_PARAMS = models.NODE_PARAMS["damper"]
    SUPERVISED = (CURRENT,)  # the watchdog's

    def __init__(self, name: str, **kwargs) -> None:
        BlockNode.__init__(self, name, **kwargs)
        LifecycleNodeMixin.__init__(self)
        self.enabled = False
        self.fault: str | None = None
        self.watchdog = CommandWatchdog(CURRENT, self.extra["watchdog.period_s"], self.extra["failsafe_current"])
        self._last_exchange = time.monotonic()
        self.create_service(Trigger, "~/emergency_stop", self._on_emergency_stop)
        if self.mode == "realtime":
            self.create_timer(min(0.005, self.watchdog.period_s / 4), self._watch,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        if self.extra["autostart"]:
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise SetupError(f"{self.get_name()}: configure failed: {self.fault}")
            self.trigger_activate()

    def make_block(self):
        return None  # built by on_configure

    # ----------------------------------------------------------------- lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            block = self.block_cls()
            backend = None
            if self.extra["backend"] == "udp":
                key = load_key(self.extra["udp.key_file"]) if self.extra["udp.key_file"] else None
                backend = UdpBackend(self.extra["udp.bind"], self.extra["udp.peer"], self.extra["udp.timeout_s"],
                                     self.extra["udp.retries"], key, lockstep=self.mode == "lockstep")
                backend.open()
            block.attach(backend)
            block.failsafe_current = self.extra["failsafe_current"]
            block.reset(self.block_params)
            block.prepare(self.h)  # the simulated rig's loop and its specimen's kernel, before any exchange
        except (BackendError, CalibrationError, ParameterError, ValueError) as exc:
            self.fault = str(exc)
            self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        self.block, self.fault = block, None
        self.get_logger().info(f"configured: {block.backend.name} backend, calibration {block.cal.source}")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.block.leave_safe()
        self.fault = None
        self.enabled = True
        self._last_exchange = time.monotonic()
        self.get_logger().info("active: rig I/O running")
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_io("deactivated")
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._close()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.block is not None:
            self._stop_io("shutdown")
            self._close()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.get_logger().error(f"error processing from '{state.label}': rig to safe state, I/O closed")
        if self.block is not None:
            self._stop_io("error")
            self._close()
        return TransitionCallbackReturn.SUCCESS

    def _LifecycleNodeMixin__on_change_state(self, request, response):  # noqa: N802 (rclpy's private name)
        """``~/change_state``: an unavailable transition is refused, not raised (rclpy's handler would
        raise and take the node, and with it the rig's supervision, down)."""
        wanted = request.transition.label or request.transition.id
        available = [t[:2] for t in self._state_machine.available_transitions]
        if not any(wanted in t for t in available):
            self.get_logger().warning(f"transition {wanted!r} refused in state '{self.lifecycle_state()}'; "
                                      f"available: {', '.join(label for _, label in available)}")
            response.success = False
            return response
        return LifecycleNodeMixin._LifecycleNodeMixin__on_change_state(self, request, response)

    def _stop_io(self, reason: str) -> None:
        self.enabled = False
        self.pause()
        self.block.enter_safe(reason)
        self._safe_exchange()
        self.get_logger().info(f"{reason}: rig in its safe state")

    def _close(self) -> None:
        self.block.backend.close()
        self.block = None

    def on_exit(self) -> None:
        """Leaving the process (SIGINT, SIGTERM, end of run): rig safe, I/O closed, counters logged."""
        super().on_exit()
        if self.block is not None:
            self.get_logger().info("I/O summary: " + ", ".join(
                f"{k}={v}" for k, v in self.diagnostic_values().items() if k.startswith(("udp.", "clamped.", "rig_"))))
        try:
            self.trigger_shutdown()
        except _rclpy.RCLError:  # the context is already shut down (signal): no transition event can be published
            pass
        if self.block is not None:
            self.on_shutdown(None)

    def lifecycle_state(self) -> str:
        return self._state_machine.current_state[1]

    # ----------------------------------------------------------------- stepping and safety
    def filter_inputs(self, values):
        if self.mode == "realtime" and CURRENT in values:
            if self.watchdog.check(self.input_age(CURRENT), self.emit_event):
                values[CURRENT] = self.watchdog.failsafe
        return values

    def step_block(self, inputs):
        try:
            out = super().step_block(inputs)
        except BackendError as exc:
            self._on_fault(str(exc))
            return None
        self._last_exchange = time.monotonic()
        return out

    def _safe_exchange(self) -> None:
        """One exchange in the safe state now, so the rig is told without waiting for a step."""
        try:
            self.block.step({t: self.held[t] for t in self.block_cls.INPUTS}, self.h)
        except BackendError as exc:
            self.get_logger().error(f"could not command the safe state: {exc}")

    def _on_fault(self, reason: str) -> None:
        self.fault = reason
        self.get_logger().error(f"rig I/O fault: {reason}; rig to its safe state")
        if self.mode == "lockstep":
            self.block.enter_safe(reason)
            self._safe_exchange()
            self.fail(f"rig I/O fault: {reason}")
        else:
            self.trigger_deactivate()

    def _watch(self) -> None:
        """Realtime: no exchange for a watchdog period -> hold the rig in its safe state."""
        if not (self.enabled and self.running) or self.block is None:
            return
        idle = time.monotonic() - self._last_exchange
        if idle > self.watchdog.period_s and self.block.safe_reason is None:
            self.emit_event("safe_state", f"no exchange for {idle * 1e3:.1f} ms (> {self.watchdog.period_s * 1e3:.1f} "
                            "ms): inputs stopped; rig to its safe state", 2)
            self.block.enter_safe("inputs stopped")
            self._safe_exchange()
        elif idle <= self.watchdog.period_s and self.block.safe_reason == "inputs stopped":
            self.block.leave_safe()

    def _on_emergency_stop(self, request, response):
        if self.block is None:
            response.success, response.message = False, f"not configured (state {self.lifecycle_state()})"
            return response
        self.block.emergency_stop()
        self._safe_exchange()
        x, i = self.block.measured["displacement"][0], self.block.i_prev[0]
        self.emit_event("estop", "EMERGENCY STOP: rig latched in its safe state", 2)
        response.success = True
        response.message = (f"emergency stop latched: rig holding at {x * 1e3:.2f} mm, {i:.3f} A; "
                            "deactivate and activate to clear")
        return response

    # ----------------------------------------------------------------- diagnostics
    def health(self):
        if self.block is not None and self.block.estop:
            return DiagnosticStatus.ERROR, "emergency stop latched"
        if self.fault:
            return DiagnosticStatus.ERROR, f"fault: {self.fault}"
        level, message = super().health()
        state = self.lifecycle_state()
        if state != "active":
            return DiagnosticStatus.WARN, f"{state}: rig not running"
        if self.block.safe_reason:
            return DiagnosticStatus.WARN, f"safe state: {self.block.safe_reason}"
        if self.watchdog.warning():
            return DiagnosticStatus.WARN, self.watchdog.warning()
        return level, message

    def diagnostic_values(self) -> dict:
        values = {**super().diagnostic_values(), **self.watchdog.diagnostics(), "lifecycle": self.lifecycle_state()}
        b = self.block
        if b is None:
            return values
        values.update(b.backend.health())
        values.update({
            "safe_state": b.safe_reason or "", "estop": str(b.estop),
            "rig_status": b.status_text(), "rig_status_seen": b.status_text(seen=True),
            "measured_displacement_mm": f"{b.measured['displacement'][0] * 1e3:.4f}",
            "measured_force_n": f"{b.measured['force'][0]:.3f}",
            "measured_current_a": f"{b.measured['current'][0]:.4f}",
            **{f"clamped.{c}": str(int(v[0])) for c, v in b.clamped.items()},
        })
        return values


def main(args=None):
    raise SystemExit(run(HilsBridgeNode, "damper", args))

