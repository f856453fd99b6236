"""Tests of the HILS bridge signal chain block (clamps, rate limits, calibration, safe state) on the sim backend.

The demands the bridge actually sends are recorded by wrapping ``block.backend.exchange`` and converted back to
SI with ``block.cal``.  Exchange step h = 1 ms.
"""

import math

import numpy as np
import pytest
import yaml

from hils_bridge.calibration import default_file
from hils_bridge.chain import CLAMPS, HilsBridge, HilsBridgeCarrera, HilsBridgeViscous
from hils_bridge.models import MODELS
from hils_bridge.protocol import Status
from hils_bridge.servo_rig import effective_delay

H = 1e-3


class Spy:
    """Records every exchange of the block's backend: channel demands, safe and estop flags."""

    def __init__(self, block):
        self.block, self.calls = block, []
        inner = block.backend.exchange

        def exchange(x_raw, i_raw, h, safe=False, estop=False):
            self.calls.append((np.array(x_raw, dtype=float), np.array(i_raw, dtype=float), h, safe, estop))
            return inner(x_raw, i_raw, h, safe, estop)

        block.backend.exchange = exchange

    @property
    def x(self) -> np.ndarray:
        """Displacement demands sent, SI, shape (exchanges, n)."""
        return np.array([self.block.cal["displacement_demand"].to_si(c[0]) for c in self.calls])

    @property
    def i(self) -> np.ndarray:
        """Current demands sent, SI, shape (exchanges, n)."""
        return np.array([self.block.cal["current_demand"].to_si(c[1]) for c in self.calls])

    @property
    def flags(self) -> list[tuple[bool, bool]]:
        return [(c[3], c[4]) for c in self.calls]


def make(params=None, cls=HilsBridge):
    block = cls()
    out = block.reset(params or {})
    return block, Spy(block), out


def step(block, x, i=0.0, v=0.0):
    n = block.n
    return block.step({"damper/displacement": np.full(n, x, dtype=float), "damper/velocity": np.full(n, v, dtype=float),
                       "damper/current_cmd": np.full(n, i, dtype=float)}, H)["damper/force"]


def drive(block, xs, i_s=None):
    """Step through sequences; returns (forces, measured displacement after each step, x_prev after each step)."""
    i_s = np.zeros(len(xs)) if i_s is None else np.broadcast_to(i_s, (len(xs),))
    forces, measured, sent = [], [], []
    for x, i in zip(xs, i_s):
        forces.append(step(block, x, i).copy())
        measured.append(block.measured["displacement"].copy())
        sent.append(block.x_prev.copy())
    return np.array(forces)[:, 0], np.array(measured)[:, 0], np.array(sent)[:, 0]


def counts(block) -> dict:
    return {c: int(block.clamped[c][0]) for c in CLAMPS}


def only(name, value) -> dict:
    return {c: (value if c == name else 0) for c in CLAMPS}


def sine(steps, amplitude, f_hz):
    return amplitude * np.sin(2 * math.pi * f_hz * np.arange(steps) * H)


# ----------------------------------------------------------------------------------------------------------------------
# Clamps, each on its own, applied and counted
# ----------------------------------------------------------------------------------------------------------------------
def test_displacement_clamp():
    block, spy, _ = make({"limits.displacement_m": 0.002, "limits.velocity_m_s": 20.0})
    demand = sine(1000, 0.004, 2.0)  # 4 mm at 2 Hz: 50 mm/s, far below the 20 m/s rate limit
    _, measured, sent = drive(block, demand)
    expected = np.clip(demand, -0.002, 0.002)
    np.testing.assert_array_equal(sent, expected)
    np.testing.assert_allclose(spy.x[:, 0], expected, rtol=0.0, atol=1e-15)
    assert counts(block) == only("displacement", int(np.count_nonzero(np.abs(demand) > 0.002)))
    assert counts(block)["displacement"] > 300
    # the rig is driven to the limit and no further than its loop overshoots at the corner of the clipped sine
    assert np.abs(measured).max() <= 0.002 * 1.02
    assert measured[124] == pytest.approx(0.002, abs=1e-9)  # settled on the flat top (peak of the sine)
    assert measured[374] == pytest.approx(-0.002, abs=1e-9)


def test_displacement_clamp_holds_the_rig_at_the_limit():
    block, spy, _ = make({"limits.displacement_m": 0.003, "limits.velocity_m_s": 20.0})
    _, measured, _ = drive(block, np.full(400, -0.01))
    assert np.all(spy.x[:, 0] >= -0.003 - 1e-15)
    assert measured[-1] == pytest.approx(-0.003, abs=1e-12)
    assert counts(block) == only("displacement", 400)


def test_velocity_clamp_rate_limits_a_step():
    block, spy, _ = make({"limits.velocity_m_s": 0.5})
    dx = 0.5 * H
    _, _, sent = drive(block, np.concatenate([np.full(40, 0.01), np.full(60, -0.004)]))
    steps = np.diff(np.concatenate([[0.0], sent]))
    assert np.abs(steps).max() <= dx * (1 + 1e-9)
    np.testing.assert_allclose(steps[:19], dx, rtol=1e-9)  # 0 -> 10 mm in 20 steps of 0.5 mm
    np.testing.assert_allclose(steps[40:67], -dx, rtol=1e-9)  # 10 -> -4 mm in 28 steps
    assert sent[39] == pytest.approx(0.01, abs=1e-15) and sent[-1] == pytest.approx(-0.004, abs=1e-15)
    sent_raw = spy.x[:, 0]
    np.testing.assert_allclose(sent_raw, sent, rtol=0.0, atol=1e-15)
    limited = int(np.count_nonzero(sent != np.concatenate([np.full(40, 0.01), np.full(60, -0.004)])))
    assert counts(block) == only("velocity", limited)  # counted exactly where applied
    assert 19 + 27 <= limited <= 20 + 28  # the arriving step may or may not touch the bound (round-off)


def test_current_clamp():
    block, spy, _ = make()
    demand = np.array([3.0, 3.0, 3.0, -0.5, -0.5, 1.0, 2.0, 2.5, 0.0])
    drive(block, np.zeros(demand.size), demand)
    np.testing.assert_allclose(spy.i[:, 0], np.clip(demand, 0.0, 2.0), rtol=0.0, atol=1e-15)
    assert counts(block) == only("current", 6)
    assert block.measured["current"][0] == pytest.approx(0.0, abs=1e-12)


def test_current_clamp_limit_parameter():
    block, spy, _ = make({"limits.current_a": 0.75})
    drive(block, np.zeros(5), np.array([0.5, 1.0, 2.0, 0.75, -1.0]))
    np.testing.assert_allclose(spy.i[:, 0], [0.5, 0.75, 0.75, 0.75, 0.0], atol=1e-15)
    assert counts(block) == only("current", 3)
    # the rig's amplifier delivers what was sent
    assert block.measured["current"][0] == pytest.approx(0.0, abs=1e-12)


def test_current_rate_clamp():
    block, spy, _ = make({"limits.current_rate_a_s": 500.0})
    drive(block, np.zeros(12), np.array([2.0] * 6 + [0.0] * 6))
    np.testing.assert_allclose(spy.i[:, 0], [0.5, 1.0, 1.5, 2.0, 2.0, 2.0, 1.5, 1.0, 0.5, 0.0, 0.0, 0.0],
                               rtol=0.0, atol=1e-15)
    np.testing.assert_array_equal(block.i_prev, [0.0])
    assert counts(block) == only("current_rate", 6)


def test_current_rate_clamp_follows_on_the_rig():
    block, _, _ = make({"limits.current_rate_a_s": 500.0})
    seen = []
    for _ in range(4):
        step(block, 0.0, 2.0)
        seen.append(block.measured["current"][0])
    np.testing.assert_allclose(seen, [0.5, 1.0, 1.5, 2.0], atol=1e-12)  # 13 kHz amplifier: within the step


def _force_run(limit=None):
    params = {} if limit is None else {"limits.force_n": limit}
    block, _, _ = make(params)
    forces, measured, _ = drive(block, sine(400, 0.003, 5.0), np.full(400, 1.0))
    return block, forces, measured


def test_force_clamp():
    _, free, free_x = _force_run()
    block, capped, capped_x = _force_run(50.0)
    assert np.abs(free).max() > 1000.0
    np.testing.assert_array_equal(capped, np.clip(free, -50.0, 50.0))
    assert counts(block) == only("force", int(np.count_nonzero(np.abs(free) > 50.0)))
    np.testing.assert_array_equal(capped_x, free_x)  # only the output is clipped, not the rig


# ----------------------------------------------------------------------------------------------------------------------
# Safe state and emergency stop
# ----------------------------------------------------------------------------------------------------------------------
def _moving_block(**params):
    block, spy, _ = make({"rig.failsafe_current_a": 0.25, **params})
    block.failsafe_current = 0.25
    drive(block, sine(100, 0.008, 4.0), np.full(100, 1.0))  # moving at ~0.2 m/s at 1 A
    return block, spy


def test_enter_safe_holds_the_last_measured_position_at_the_failsafe_current():
    block, spy = _moving_block()
    block.enter_safe("test")
    block.enter_safe("another")
    assert block.safe_reason == "test"
    held, statuses = [], []
    for k in range(300):
        before = block.measured["displacement"].copy()
        step(block, 0.03 * (-1) ** k, 2.0)  # wild demands, ignored
        held.append(before[0])
        statuses.append(int(block.status[0]))
    sent_x, sent_i = spy.x[100:, 0], spy.i[100:, 0]
    np.testing.assert_allclose(sent_x, held, rtol=0.0, atol=1e-15)
    np.testing.assert_allclose(sent_i, 0.25, rtol=0.0, atol=1e-15)
    assert spy.flags[100:] == [(True, False)] * 300 and spy.flags[99] == (False, False)
    assert all(s & Status.SAFE_STATE for s in statuses) and not any(s & Status.ESTOP for s in statuses)
    assert abs(held[-1] - held[0]) < 2e-3  # held about where safe began (some coasting)
    assert np.ptp(held[-50:]) < 1e-12
    assert block.measured["current"][0] == pytest.approx(0.25, abs=1e-12)


def test_leave_safe_resumes_rate_limited():
    block, spy = _moving_block()
    block.enter_safe("test")
    for _ in range(100):
        step(block, 0.0, 1.0)
    held = spy.x[-1, 0]
    block.leave_safe()
    assert block.safe_reason is None
    for _ in range(200):
        step(block, 0.02, 1.0)
    resumed = spy.x[199:, 0]  # from the last held demand on
    assert spy.flags[-1] == (False, False)
    assert resumed[0] == held
    assert np.abs(np.diff(resumed)).max() <= 1.0 * H * (1 + 1e-9)
    assert np.abs(np.diff(resumed)).max() == pytest.approx(1.0 * H, rel=1e-9)
    assert resumed[-1] == pytest.approx(0.02, abs=1e-15)
    assert block.measured["displacement"][0] == pytest.approx(0.02, abs=1e-9)
    # the current ramps from the fail-safe current at the current rate limit (2000 A/s -> 2 A per step)
    assert spy.i[200, 0] == pytest.approx(1.0, abs=1e-15)
    block2, spy2 = _moving_block(**{"limits.current_rate_a_s": 100.0})
    block2.enter_safe("x")
    step(block2, 0.0, 1.0)
    block2.leave_safe()
    step(block2, 0.0, 1.0)
    assert spy2.i[-1, 0] == pytest.approx(0.25 + 0.1, abs=1e-12)


def test_emergency_stop_latches_until_reset():
    block, spy = _moving_block()
    block.emergency_stop()
    step(block, 0.0, 1.0)
    assert spy.flags[-1] == (True, True)
    assert block.status[0] & Status.ESTOP and block.status[0] & Status.SAFE_STATE
    block.leave_safe()  # does not clear an emergency stop
    assert block.estop and block.safe_reason == "emergency stop"
    for _ in range(50):
        step(block, 0.02, 1.0)
    assert spy.flags[-50:] == [(True, True)] * 50
    assert block.status[0] & Status.ESTOP
    assert "ESTOP" in block.status_text() and "SAFE_STATE" in block.status_text(seen=True)
    np.testing.assert_allclose(spy.i[-50:, 0], 0.25, atol=1e-15)
    block.reset({"rig.failsafe_current_a": 0.25})
    assert not block.estop and block.safe_reason is None
    spy = Spy(block)
    for _ in range(300):
        step(block, 0.01, 1.0)
    assert spy.flags == [(False, False)] * 300
    assert block.status[0] == 0
    assert block.measured["displacement"][0] == pytest.approx(0.01, abs=1e-9)


# ----------------------------------------------------------------------------------------------------------------------
# Calibration transparency, reset, determinism
# ----------------------------------------------------------------------------------------------------------------------
def _history(params):
    block, _, _ = make(params)
    t = np.arange(600) * H
    currents = np.where(np.sin(2 * math.pi * 7.0 * t) > 0, 1.5, 0.1)
    forces, measured, _ = drive(block, sine(600, 0.004, 6.0) + sine(600, 0.001, 23.0), currents)
    return forces, measured, block


def test_calibration_is_transparent_in_range(tmp_path):
    doc = {"version": 1, "channels": {
        "displacement_demand": {"gain": 120.0, "offset": 1.25, "min": -10.0, "max": 10.0, "unit": "V"},
        "current_demand": {"gain": -2.5, "offset": -0.5, "min": -10.0, "max": 10.0, "unit": "V"},
        "displacement": {"gain": 150.0, "offset": -0.75, "min": -10.0, "max": 10.0, "unit": "V"},
        "force": {"gain": 3.0e-4, "offset": 0.3, "min": -10.0, "max": 10.0, "unit": "V"},
        "current": {"gain": 1.2, "offset": 0.2, "min": -10.0, "max": 10.0, "unit": "V"},
    }}
    path = tmp_path / "other.yaml"
    path.write_text(yaml.safe_dump(doc))
    ref_f, ref_x, ref_block = _history({})
    f, x, block = _history({"calibration_file": str(path)})
    assert block.cal.source == str(path) and ref_block.cal.source == str(default_file())
    assert np.abs(ref_f).max() > 1000.0
    np.testing.assert_allclose(f, ref_f, rtol=1e-9, atol=1e-9 * np.abs(ref_f).max())
    np.testing.assert_allclose(x, ref_x, rtol=1e-9, atol=1e-9 * np.abs(ref_x).max())
    assert not np.any(block.status_seen & Status.OVER_RANGE)


def test_reset_output_and_batch_shape():
    block = HilsBridge()
    out = block.reset({"tau": np.array([2e-3, 3e-3, 4e-3])})
    assert set(out) == {"damper/force"}
    np.testing.assert_array_equal(out["damper/force"], np.zeros(3))
    f = step(block, 0.001, 1.0)
    assert f.shape == (3,) and np.all(np.isfinite(f))
    assert set(block.OUTPUTS) == {"damper/force"}
    assert MODELS == {"damper": {"mr_dynamic": HilsBridge, "mr_carrera": HilsBridgeCarrera,
                                 "viscous": HilsBridgeViscous}}


def test_two_identical_runs_are_bitwise_equal():
    a_f, a_x, _ = _history({})
    b_f, b_x, _ = _history({})
    np.testing.assert_array_equal(a_f, b_f)
    np.testing.assert_array_equal(a_x, b_x)
    # a reset block replays the same history
    block, _, _ = make()
    first = drive(block, sine(100, 0.004, 6.0), np.full(100, 1.0))[0]
    block.reset({})
    np.testing.assert_array_equal(drive(block, sine(100, 0.004, 6.0), np.full(100, 1.0))[0], first)


def test_jacobi_element_output_depends_on_earlier_inputs_only():
    """With a 2 ms transport delay the first two outputs cannot see any input: exactly 0 N whatever is sent."""
    runs = []
    for x0, i0 in ((0.0, 0.0), (0.005, 2.0)):
        block, _, _ = make({"rig.transport_delay_s": 0.002})
        runs.append(drive(block, [x0, x0, 0.0, 0.0], [i0, i0, 0.0, 0.0])[0])
    np.testing.assert_array_equal(runs[0][:2], 0.0)
    np.testing.assert_array_equal(runs[1][:2], 0.0)
    assert runs[0][2] == 0.0 and abs(runs[1][2]) > 1.0  # the third output sees the first input
    # without transport delay, output 1 already sees input 1 through the loop (rig dynamics over the step)
    block, _, _ = make()
    assert abs(step(block, 0.005, 0.0)[0]) > 0.0


# ----------------------------------------------------------------------------------------------------------------------
# Viscous specimen: the rig tracks a slow sine
# ----------------------------------------------------------------------------------------------------------------------
def test_viscous_bridge_measures_c_p_times_actual_velocity():
    c_p = 3000.0
    block, spy, _ = make({"C_p": c_p}, cls=HilsBridgeViscous)
    steps, amplitude, f_hz = 2000, 0.005, 1.0
    forces, measured, _ = drive(block, sine(steps, amplitude, f_hz), np.zeros(steps))
    # the load cell measures C_p times the actuator's velocity over each step
    actual_v = np.diff(np.concatenate([[0.0], measured])) / H
    np.testing.assert_allclose(forces, c_p * actual_v, rtol=0.0, atol=1e-9 * np.abs(forces).max())
    # the rig tracks at 1 Hz: amplitude within 0.5 %, delayed by the effective delay
    omega = 2 * math.pi * f_hz
    assert np.abs(measured[1000:]).max() == pytest.approx(amplitude, rel=5e-3)
    t_mid = np.arange(steps) * H + H / 2  # the velocity over step k is centred at t_k + h / 2
    delay = effective_delay(block.params, H)
    model = c_p * amplitude * omega * np.cos(omega * (t_mid - delay))
    err = np.abs(forces[200:] - model[200:]).max()
    assert err < 0.02 * c_p * amplitude * omega, f"force off by {err / (c_p * amplitude * omega):.2%}"
    assert block.status_seen[0] == 0


def test_force_scale_applies_to_the_measured_force_not_the_specimen():
    """Sec. 6.4: the bridge scales the load-cell force it passes on; the rig's specimen delivers its real force."""
    plain, _, _ = make()
    scaled, _, _ = make({"force_scale": 0.36})
    for k in range(200):
        x = 4e-3 * np.sin(2 * np.pi * 4 * k * H)
        f_plain, f_scaled = step(plain, x, 1.0), step(scaled, x, 1.0)
    np.testing.assert_array_equal(scaled.measured["force"], plain.measured["force"])
    np.testing.assert_allclose(f_scaled, 0.36 * f_plain, rtol=1e-12)
    assert abs(f_plain[0]) > 10.0
