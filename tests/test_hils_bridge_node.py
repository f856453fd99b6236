"""On a real bridge process: the lifecycle runs through the standard services, the watchdog fails safe
within its period (measured), and the emergency stop and the clamp counters act."""

from __future__ import annotations

import os
import subprocess
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from mrs_testing.graph_util import call, isolated_env, needs_install

pytestmark = [needs_install, pytest.mark.graph]
WATCHDOG_S = 0.05


class Rig:
    """A bridge process (``bridge`` node) and a client that plays the plant and the controller."""

    def __init__(self, domain: int, *params: str) -> None:
        exe = os.path.join(os.environ["MRS_INSTALL"], "hils_bridge", "lib", "hils_bridge", "hils_bridge_node")
        args = [exe, "--ros-args", "-r", "__node:=bridge", "-p", "mode:=realtime", "-p",
                f"watchdog.period_s:={WATCHDOG_S}"]
        for p in params:
            args += ["-p", p]
        self.proc = subprocess.Popen(args, env=isolated_env(domain), stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("tester", context=self.ctx)
        self.pubs = {t: self.node.create_publisher(Float64, t, 100)
                     for t in ("damper/displacement", "damper/velocity", "damper/current_cmd")}
        self.forces, self.diag = [], {}
        self.node.create_subscription(WrenchStamped, "damper/force",
                                      lambda m: self.forces.append(m.wrench.force.z), 100)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        end = time.monotonic() + 90.0  # up: imported, kernels compiled or loaded, diagnostics flowing
        while not self.diag and time.monotonic() < end and self.proc.poll() is None:
            self.executor.spin_once(timeout_sec=0.1)

    def _on_diag(self, msg) -> None:
        for s in msg.status:
            if s.name == "/bridge":
                self.diag = {"level": s.level, "message": s.message, **{kv.key: kv.value for kv in s.values}}

    def call(self, srv_type, name, request):
        response = call(self.node, srv_type, name, request)  # (spins the node in its own executor)
        self.executor.add_node(self.node)
        return response

    def state(self) -> str:
        return self.call(GetState, "/bridge/get_state", GetState.Request()).current_state.label

    def transition(self, tid: int) -> bool:
        request = ChangeState.Request(transition=Transition(id=tid))
        return self.call(ChangeState, "/bridge/change_state", request).success

    def drive(self, seconds: float, x: float = 0.002, current: float | None = 1.0, rate_hz: float = 500.0) -> None:
        """Publish the plant's and controller's messages at ``rate_hz`` (current None: controller silent)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.pubs["damper/displacement"].publish(Float64(data=x))
            self.pubs["damper/velocity"].publish(Float64(data=0.0))
            if current is not None:
                self.pubs["damper/current_cmd"].publish(Float64(data=current))
            self.executor.spin_once(timeout_sec=1.0 / rate_hz)

    def wait_diag(self, predicate, timeout: float = 5.0, **drive) -> dict:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.drive(0.05, **drive)
            if self.diag and predicate(self.diag):
                return self.diag
        raise AssertionError(f"diagnostics never satisfied the condition; last: {self.diag}")

    def close(self) -> str:
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)
        if self.proc.poll() is None:
            self.proc.send_signal(2)
        out, _ = self.proc.communicate(timeout=20)
        return out


@pytest.mark.timeout(120)
def test_lifecycle_transitions_through_standard_services(domain):
    rig = Rig(domain)
    try:
        assert rig.state() == "unconfigured"
        rig.drive(0.5)
        assert rig.forces == []  # nothing runs before configure + activate
        assert rig.transition(Transition.TRANSITION_CONFIGURE) and rig.state() == "inactive"
        rig.drive(0.5)
        assert rig.forces == []
        assert rig.transition(Transition.TRANSITION_ACTIVATE) and rig.state() == "active"
        rig.drive(1.5)
        n_active = len(rig.forces)
        print(f"active: {n_active} force messages in 1.5 s")
        assert n_active > 100
        assert rig.transition(Transition.TRANSITION_DEACTIVATE) and rig.state() == "inactive"
        rig.drive(0.3)
        settled = len(rig.forces)
        rig.drive(0.5)
        assert len(rig.forces) == settled  # deactivated: no more exchanges
        assert rig.transition(Transition.TRANSITION_CLEANUP) and rig.state() == "unconfigured"
        assert not rig.transition(Transition.TRANSITION_ACTIVATE)  # not allowed from unconfigured
        assert rig.transition(Transition.TRANSITION_UNCONFIGURED_SHUTDOWN) and rig.state() == "finalized"
    finally:
        log = rig.close()
    assert "rig in its safe state" in log, log[-2000:]


@pytest.mark.timeout(60)
def test_configure_failure_is_reported_and_leaves_unconfigured(domain):
    rig = Rig(domain, "backend:=udp", "udp.bind:=not-an-address")
    try:
        assert not rig.transition(Transition.TRANSITION_CONFIGURE)
        assert rig.state() == "unconfigured"
    finally:
        log = rig.close()
    print(log[-600:])
    assert "configure failed" in log and "udp.bind = 'not-an-address' is invalid" in log and "host:port" in log


@pytest.mark.timeout(120)
def test_watchdog_failsafe_within_its_period_emergency_stop_and_clamps(domain):
    rig = Rig(domain, "autostart:=true", "failsafe_current:=0.0")
    try:
        rig.drive(1.0)
        on = rig.wait_diag(lambda d: float(d.get("measured_current_a", 0)) > 0.99)
        assert on["failsafe_active"] == "False" and on["lifecycle"] == "active"
        # the controller goes silent; the plant keeps stepping the bridge
        t_silent = time.monotonic()
        d = rig.wait_diag(lambda d: d["failsafe_active"] == "True" and float(d["measured_current_a"]) < 1e-6,
                          current=None)
        age_ms = float(d["watchdog_last_trip_age_ms"])
        print(f"watchdog: period {WATCHDOG_S * 1e3:.0f} ms, fail-safe applied {age_ms:.2f} ms after the last "
              f"command (latency {age_ms - WATCHDOG_S * 1e3:.2f} ms beyond the period); seen by the client after "
              f"{(time.monotonic() - t_silent) * 1e3:.0f} ms (diagnostics at 1 Hz)")
        assert WATCHDOG_S * 1e3 <= age_ms <= WATCHDOG_S * 1e3 + 15.0  # the next 2 ms input, plus scheduling
        assert int(d["failsafe_events"]) == int(on["failsafe_events"]) + 1
        assert d["level"] == b"\x01" and "fail-safe" in d["message"]  # WARN, not an error
        # commands resume -> commanded current restored
        rig.wait_diag(lambda d: d["failsafe_active"] == "False" and float(d["measured_current_a"]) > 0.99)
        # clamps: a demand beyond the +/-50 mm stroke limit
        rig.wait_diag(lambda d: int(d["clamped.displacement"]) > 0, x=0.2)
        d = rig.wait_diag(lambda d: abs(float(d["measured_displacement_mm"]) - 50.0) < 0.5, x=0.2)
        print("clamped:", {k: v for k, v in d.items() if k.startswith("clamped.")})
        assert int(d["clamped.velocity"]) > 0  # the 0 -> 50 mm move was rate limited too
        # emergency stop: latched safe state, current to fail-safe although 1 A is commanded
        resp = rig.call(Trigger, "/bridge/emergency_stop", Trigger.Request())
        print("emergency stop:", resp.message)
        assert resp.success and "latched" in resp.message
        d = rig.wait_diag(lambda d: d["estop"] == "True" and float(d["measured_current_a"]) < 1e-6, x=0.0)
        assert d["level"] == b"\x02" and "emergency stop" in d["message"]
        held = float(d["measured_displacement_mm"])
        rig.drive(0.5, x=-0.01)
        d = rig.wait_diag(lambda d: True, x=-0.01)
        assert abs(float(d["measured_displacement_mm"]) - held) < 0.05  # holds position, ignores the demand
        # cleared only by deactivate + activate
        assert rig.transition(Transition.TRANSITION_DEACTIVATE) and rig.transition(Transition.TRANSITION_ACTIVATE)
        rig.wait_diag(lambda d: d["estop"] == "False" and float(d["measured_current_a"]) > 0.99)
    finally:
        log = rig.close()
    assert "stale for" in log and "EMERGENCY STOP" in log
