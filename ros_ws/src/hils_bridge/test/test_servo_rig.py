"""Tests of the simulated servo-hydraulic rig (thesis Secs. 6.2-6.3.1): loop dynamics, limits, noise, safe state.

The rig is stepped directly (SI units) or through :class:`RigStation` (channel units, shipped calibration); the
specimen is the ideal viscous damper (cheap, and its force ``C_p v`` exposes the actuator's velocity) or the
dynamic MR damper.  Exchange step h = 1 ms throughout.
"""

import functools
import math

import numpy as np
import pytest

from hils_bridge.calibration import load_calibration
from hils_bridge.identification import analytic_response, broadband_demand, frequency_response
from hils_bridge.protocol import Status
from hils_bridge.servo_rig import RIG_PARAMS, RigStation, ServoHydraulicRig, effective_delay
from mr_core.block import resolve_params
from mr_damper_model.dynamic_damper import MRDamper
from mr_damper_model.viscous_damper import ViscousDamper

H = 1e-3
BANDWIDTH_HZ, ZETA = 40.0, 0.707


def rig_params(**over) -> dict:
    """Validated rig parameters; keyword names without the ``rig.`` prefix."""
    return resolve_params(RIG_PARAMS, {f"rig.{k}": v for k, v in over.items()}, "rig")


def wn_rad_s(bandwidth_hz: float = BANDWIDTH_HZ, zeta: float = ZETA) -> float:
    """w_n of a 2nd-order low-pass with the given -3 dB bandwidth (independent of the module's helper)."""
    z2 = zeta * zeta
    return 2.0 * math.pi * bandwidth_hz / math.sqrt(1.0 - 2.0 * z2 + math.sqrt(4.0 * z2 * z2 - 4.0 * z2 + 2.0))


def run(x_demand, i_demand=None, specimen=None, specimen_params=None, n=1, **over) -> dict:
    """Step a fresh rig through the demand sequences (shape (steps,) or (steps, n)).

    Returns arrays of shape (steps + 1, n): index 0 is the measurement at t0 (reset), index k + 1 the
    measurement after the k-th exchange.
    """
    rig = ServoHydraulicRig(rig_params(**over), specimen or ViscousDamper())
    x_demand = np.asarray(x_demand, dtype=float)
    i_demand = np.zeros_like(x_demand) if i_demand is None else np.asarray(i_demand, dtype=float)
    rows = [rig.reset(specimen_params or {}, n)]
    for xd, idm in zip(x_demand, i_demand):
        rows.append(rig.step(np.broadcast_to(xd, (n,)).copy(), np.broadcast_to(idm, (n,)).copy(), H))
    return {key: np.array([r[key] for r in rows]) for key in rows[0]}


def step_response(t: np.ndarray, wn: float, zeta: float) -> np.ndarray:
    """Unit step response of w_n^2 / (s^2 + 2 zeta w_n s + w_n^2), 0 for t <= 0 (zeta < 1)."""
    wd = wn * math.sqrt(1.0 - zeta * zeta)
    tp = np.maximum(t, 0.0)
    s = 1.0 - np.exp(-zeta * wn * tp) * (np.cos(wd * tp) + zeta / math.sqrt(1.0 - zeta * zeta) * np.sin(wd * tp))
    return np.where(t > 0.0, s, 0.0)


# ----------------------------------------------------------------------------------------------------------------------
# Loop dynamics
# ----------------------------------------------------------------------------------------------------------------------
EXCITATION = broadband_demand(20.0, H, rms=1e-3, seed=3)


@functools.cache
def identified(transport: float):
    """The Fig. 6-5 identification on the simulated rig (0 A): H1 from demanded to measured displacement."""
    m = run(EXCITATION, transport_delay_s=transport)
    # the measurement at t_k (row k) answers the demand samples up to k - 1, as a sampled ZOH system does
    return m, frequency_response(EXCITATION, m["displacement"][:-1, 0], H)


@pytest.mark.parametrize("transport", [0.0, 0.0025])
def test_small_signal_frequency_response_matches_the_model(transport):
    """Fig. 6-5 procedure on the simulated rig: H1 estimate vs 2nd-order x delay x zero-order hold."""
    m, fr = identified(transport)
    assert np.all(m["status"] == 0)  # small signal: no limit touched
    band = (fr.f_hz >= 2.0) & (fr.f_hz <= 40.0)
    assert np.count_nonzero(band) > 70
    model = analytic_response(fr.f_hz[band], BANDWIDTH_HZ, ZETA, transport, H)
    mag_err = np.abs(np.abs(fr.H[band]) / np.abs(model) - 1.0)
    phase_err = np.degrees(np.abs(np.angle(fr.H[band] / model)))
    assert mag_err.max() < 0.02, f"magnitude off by {mag_err.max():.2%}"
    assert phase_err.max() < 2.0, f"phase off by {phase_err.max():.2f} deg"
    # the identified phase delay is the thesis' ~6 ms (+ the transport delay)
    assert fr.delay_ms == pytest.approx(6.5 + transport * 1e3, abs=0.3)


@pytest.mark.parametrize("transport", [0.0, 0.001, 0.0025, 0.0023, 0.0037])
@pytest.mark.parametrize("amplitude", [1e-3, 6e-3])
def test_step_response_is_the_exact_delayed_second_order_response(transport, amplitude):
    """A step demand at t0 (held by the D/A from t = 0) -> A s(t - tau_t) at every sample, to round-off.

    Non-integer tau_t / h checks the two-piece discretisation of the delayed demand; 6 mm runs the
    substep path (peak velocity above half the limit) without reaching a limit.
    """
    steps = 400
    m = run(np.full(steps, amplitude), transport_delay_s=transport)
    t = np.arange(steps + 1) * H
    expected = amplitude * step_response(t - transport, wn_rad_s(), ZETA)
    np.testing.assert_allclose(m["displacement"][:, 0], expected, rtol=0.0, atol=1e-12 * amplitude / 1e-3)
    assert np.all(m["status"] == 0)
    # settles on the demand: no steady-state error
    assert abs(m["displacement"][-1, 0] - amplitude) < 1e-12 * amplitude


def test_step_settles_without_steady_state_error_and_bandwidth_is_40_hz():
    m = run(np.full(1000, 2e-3))
    x = m["displacement"][:, 0]
    assert np.max(np.abs(x[300:] - 2e-3)) < 1e-15
    assert x.max() == pytest.approx(2e-3 * (1.0 + math.exp(-math.pi * ZETA / math.sqrt(1 - ZETA**2))), rel=1e-3)
    assert identified(0.0)[1].bandwidth_hz == pytest.approx(40.0, abs=1.0)


@pytest.mark.parametrize("bandwidth, zeta, transport", [(40.0, 0.707, 0.0), (40.0, 0.707, 0.0025),
                                                        (25.0, 0.5, 0.004), (100.0, 1.2, 0.0)])
def test_effective_delay(bandwidth, zeta, transport):
    params = rig_params(bandwidth_hz=bandwidth, damping_ratio=zeta, transport_delay_s=transport)
    expected = 2.0 * zeta / wn_rad_s(bandwidth, zeta) + transport + H / 2.0
    assert effective_delay(params, H) == pytest.approx(expected, rel=1e-12)
    # ... which is the low-frequency group delay of the model with the hold
    df = 1e-3
    phase = np.unwrap(np.angle(analytic_response(np.array([df, 2 * df]), bandwidth, zeta, transport, H)))
    assert -(phase[1] - phase[0]) / (2 * math.pi * df) == pytest.approx(expected, rel=1e-4)


def test_default_effective_delay_is_about_6_ms():
    assert effective_delay(rig_params(), H) == pytest.approx(6.1e-3, abs=0.1e-3)


# ----------------------------------------------------------------------------------------------------------------------
# Limits
# ----------------------------------------------------------------------------------------------------------------------
def test_velocity_limit():
    """A 40 mm step would peak at ~4.6 m/s: the servo-valve limits the actuator to 1 m/s."""
    m = run(np.full(300, 0.04))
    x = m["displacement"][:, 0]
    v = np.diff(x) / H
    vmax = 1.0
    assert np.abs(v).max() <= vmax * (1.0 + 1e-9), f"measured |dx/dt| reaches {np.abs(v).max():.4f} m/s"
    assert np.abs(v).max() > 0.99 * vmax  # the limit is reached, not just respected
    flagged = (m["status"][1:, 0] & Status.VELOCITY_LIMIT) != 0
    assert flagged[:10].all() and not flagged[-50:].any()
    assert abs(x[-1] - 0.04) < 1e-9  # and still arrives


def test_velocity_limit_seen_by_the_specimen():
    """The viscous specimen's force is C_p times the actuator velocity over the step: bounded by C_p v_max."""
    c_p = 1000.0
    m = run(np.full(300, 0.04), specimen_params={"C_p": c_p}, velocity_m_s=0.5)
    assert np.abs(m["force"]).max() <= c_p * 0.5 * (1.0 + 1e-9)


def test_stroke_limit():
    ramp = np.minimum(np.arange(1, 400) * 2e-4, 0.08)  # 0.2 m/s up to 80 mm, beyond the 50 mm end stop
    m = run(ramp)
    x = m["displacement"][:, 0]
    assert x.max() <= 0.05
    assert x[-1] == 0.05
    stop = (m["status"][1:, 0] & Status.STROKE_LIMIT) != 0
    assert stop[-1] and not stop[:100].any()
    assert stop[-100:].all()
    # and comes back off the stop when the demand does
    m = run(np.concatenate([ramp, np.full(300, -0.01)]))
    assert m["displacement"][-1, 0] == pytest.approx(-0.01, abs=1e-9)
    assert m["status"][-1, 0] == 0


def test_force_limit_clips_the_measurement():
    c_p = 2000.0
    t = np.arange(500) * H
    demand = 5e-3 * np.sin(2 * math.pi * 5.0 * t)  # ~0.16 m/s -> ~310 N
    free = run(demand, specimen_params={"C_p": c_p})
    capped = run(demand, specimen_params={"C_p": c_p}, force_n=100.0)
    true = free["force"][:, 0]
    assert np.abs(true).max() > 250.0
    np.testing.assert_array_equal(capped["force"][:, 0], np.clip(true, -100.0, 100.0))
    np.testing.assert_array_equal((capped["status"][:, 0] & Status.FORCE_LIMIT) != 0, np.abs(true) > 100.0)
    assert not np.any(free["status"] & Status.FORCE_LIMIT)
    # the actuator's motion is unaffected by the measurement clip
    np.testing.assert_array_equal(capped["displacement"], free["displacement"])


def test_force_limit_with_a_stiff_specimen():
    t = np.arange(300) * H
    m = run(5e-3 * np.sin(2 * math.pi * 10.0 * t), specimen_params={"C_p": 1e5})  # ~31 kN > 25 kN
    assert np.abs(m["force"]).max() == 25000.0
    assert np.any(m["status"] & Status.FORCE_LIMIT)


def test_current_limit_and_amplifier_bandwidth():
    i_demand = np.array([1.5, 1.5, 8.0, 8.0, -8.0, 0.25, 0.0])
    m = run(np.zeros(i_demand.size), i_demand, specimen=MRDamper())
    current = m["current"][1:, 0]
    # 13 kHz amplifier (tau = 12 us): at the end of a 1 ms step the current is the (clipped) demand
    np.testing.assert_allclose(current, np.clip(i_demand, -6.0, 6.0), rtol=0.0, atol=1e-12)
    assert current[2] == 6.0 and current[4] == -6.0
    limited = (m["status"][1:, 0] & Status.CURRENT_LIMIT) != 0
    np.testing.assert_array_equal(limited, np.abs(i_demand) > 6.0)
    assert m["current"][0, 0] == 0.0


def test_current_limit_parameter():
    m = run(np.zeros(3), [0.5, 1.5, -1.5], amp_current_a=1.0)
    np.testing.assert_allclose(m["current"][1:, 0], [0.5, 1.0, -1.0], atol=1e-12)
    np.testing.assert_array_equal(m["status"][1:, 0] & Status.CURRENT_LIMIT, [0, Status.CURRENT_LIMIT,
                                                                              Status.CURRENT_LIMIT])


def test_specimen_sees_the_mean_amplifier_current():
    """A slow amplifier: the MR specimen's current input is the exact mean of the first-order lag over the step."""
    bw = 200.0  # Hz, tau = 0.8 ms
    tau = 1.0 / (2 * math.pi * bw)
    m = run(np.zeros(2), [1.0, 1.0], amp_bandwidth_hz=bw)
    i1 = 1.0 - math.exp(-H / tau)
    np.testing.assert_allclose(m["current"][1:, 0], [i1, 1.0 - (1.0 - i1) * math.exp(-H / tau)], rtol=1e-12)


# ----------------------------------------------------------------------------------------------------------------------
# Load-cell noise
# ----------------------------------------------------------------------------------------------------------------------
def _sine(steps=1500, amplitude=5e-3, f=3.0):
    return amplitude * np.sin(2 * math.pi * f * np.arange(steps) * H)


def test_load_cell_noise_statistics_and_seed():
    demand = _sine()
    clean = run(demand, n=4)
    noisy = run(demand, n=4, noise_n=10.0, seed=7)
    err = noisy["force"] - clean["force"]
    assert np.abs(clean["force"]).max() > 50.0
    assert err.std() == pytest.approx(10.0, rel=0.05)
    assert abs(err.mean()) < 0.5
    assert np.all(err != 0.0)
    np.testing.assert_array_equal(noisy["displacement"], clean["displacement"])  # noise is on the measurement only
    again = run(demand, n=4, noise_n=10.0, seed=7)
    np.testing.assert_array_equal(again["force"], noisy["force"])
    other = run(demand, n=4, noise_n=10.0, seed=8)
    assert np.all(other["force"] != noisy["force"])


def test_zero_noise_is_exact():
    """noise 0: the measurement is the specimen force, bitwise: C_p (x_(k+1) - x_k) / h for the viscous specimen."""
    c_p = 2000.0
    m = run(_sine(), specimen_params={"C_p": c_p}, noise_n=0.0, seed=5)
    x = m["displacement"][:, 0]
    np.testing.assert_array_equal(m["force"][1:, 0], c_p * ((x[1:] - x[:-1]) / H))
    assert m["force"][0, 0] == 0.0


# ----------------------------------------------------------------------------------------------------------------------
# Batching
# ----------------------------------------------------------------------------------------------------------------------
def test_batch_of_mr_specimens_equals_separate_runs():
    taus = np.array([2e-3, 3e-3, 5e-3])
    steps = 400
    t = np.arange(steps) * H
    demand = 3e-3 * np.sin(2 * math.pi * 4.0 * t)
    current = np.where((t % 0.05) < 0.025, 1.0, 0.2)
    batch = run(demand, current, specimen=MRDamper(), specimen_params={"tau": taus}, n=3)
    for j, tau in enumerate(taus):
        single = run(demand, current, specimen=MRDamper(), specimen_params={"tau": float(tau)})
        for key in ("displacement", "force", "current", "status"):
            np.testing.assert_array_equal(batch[key][:, j], single[key][:, 0], err_msg=f"{key}, element {j}")
    # the parameter matters: the three force histories differ
    assert np.abs(batch["force"][:, 0] - batch["force"][:, 2]).max() > 10.0


def test_batch_with_different_demands_equals_separate_runs():
    """One element near its limits sends the whole batch through the substep path: same numbers to 1e-12."""
    c_p = np.array([500.0, 2000.0, 8000.0])
    amplitude = np.array([1e-3, 4e-3, 30e-3])  # the last one is velocity-limited (30 mm at 8 Hz)
    steps = 300
    demand = amplitude[None, :] * np.sin(2 * math.pi * 8.0 * np.arange(steps) * H)[:, None]
    batch = run(demand, specimen_params={"C_p": c_p}, n=3)
    assert np.any(batch["status"][:, 2] & Status.VELOCITY_LIMIT)
    for j in range(3):
        single = run(demand[:, j], specimen_params={"C_p": float(c_p[j])})
        np.testing.assert_allclose(batch["displacement"][:, j], single["displacement"][:, 0], rtol=0.0,
                                   atol=1e-12 * amplitude[j])
        np.testing.assert_allclose(batch["force"][:, j], single["force"][:, 0], rtol=1e-9,
                                   atol=1e-9 * np.abs(single["force"]).max())
        np.testing.assert_array_equal(batch["status"][:, j], single["status"][:, 0])


# ----------------------------------------------------------------------------------------------------------------------
# RigStation: channels and safe state
# ----------------------------------------------------------------------------------------------------------------------
class Station:
    """A RigStation on the shipped calibration with SI helpers."""

    def __init__(self, n=1, specimen_params=None, **over):
        self.cal = load_calibration()
        self.st = RigStation(self.cal, rig_params(**over), ViscousDamper())
        self.n, self.specimen_params = n, specimen_params or {}
        self.reset()

    def reset(self):
        self.m = self._si(self.st.reset(self.specimen_params, self.n))
        return self.m

    def _si(self, raw):
        out = {k: self.cal[k].to_si(raw[k]) for k in ("displacement", "force", "current")}
        out["status"] = raw["status"]
        return out

    def step(self, x, i=0.0, safe=False, estop=False):
        x_raw, _ = self.cal["displacement_demand"].to_channel(np.full(self.n, x))
        i_raw, _ = self.cal["current_demand"].to_channel(np.full(self.n, i))
        self.m = self._si(self.st.step(x_raw, i_raw, H, safe, estop))
        return self.m


def test_station_reports_si_through_the_calibration():
    s = Station()
    for _ in range(300):
        m = s.step(0.01, 1.2)
    assert m["displacement"][0] == pytest.approx(0.01, abs=1e-12)
    assert m["current"][0] == pytest.approx(1.2, abs=1e-12)
    assert s.st.rig.x[0] == pytest.approx(0.01, abs=1e-12)
    assert m["status"][0] == 0


def test_station_over_range_flag():
    """A force beyond the +/-10 V load-cell channel (25 kN) is over range; so is the force limit here."""
    s = Station(specimen_params={"C_p": 1e5}, force_n=1e6)
    forces, flags = [], []
    for k in range(20):
        m = s.step(0.04 * min(k / 10.0, 1.0))
        forces.append(m["force"][0])
        flags.append(m["status"][0])
    over = np.array([bool(f & Status.OVER_RANGE) for f in flags])
    assert over.any() and not over.all()
    # over range: the channel saturates at 10 V = 25 kN, the rig's own force limit (1 MN) is not reached
    np.testing.assert_allclose(np.abs(np.array(forces)[over]), 25000.0, rtol=1e-12)
    assert np.all(np.abs(np.array(forces)[~over]) < 25000.0)
    assert not any(f & Status.FORCE_LIMIT for f in flags)


def test_station_safe_state_holds_position_and_applies_failsafe_current():
    s = Station(failsafe_current_a=0.3)
    for k in range(98):  # moving: a 5 Hz, 8 mm sine, 1 A
        s.step(8e-3 * math.sin(2 * math.pi * 5.0 * k * H), 1.0)
    start = s.st.rig.x.copy()
    assert abs(s.st.rig.v[0]) > 0.1  # caught in motion
    seen = []
    for _ in range(400):
        m = s.step(-0.03, 2.0, safe=True)  # demands ignored
        seen.append(m["status"][0])
    assert all(f & Status.SAFE_STATE for f in seen) and not any(f & Status.ESTOP for f in seen)
    assert s.st.rig.x[0] == pytest.approx(start[0], abs=1e-12)
    assert m["displacement"][0] == pytest.approx(start[0], abs=1e-12)
    assert m["current"][0] == pytest.approx(0.3, abs=1e-12)
    # leaving the safe state resumes following the demand
    for _ in range(400):
        m = s.step(4e-3, 0.5)
    assert m["displacement"][0] == pytest.approx(4e-3, abs=1e-12)
    assert m["current"][0] == pytest.approx(0.5, abs=1e-12)
    assert m["status"][0] == 0


def test_station_safe_state_ignores_the_demand():
    runs = []
    for demand in (-0.03, 0.04):
        s = Station()
        for _ in range(20):
            s.step(5e-3)
        runs.append(np.array([s.step(demand, 1.0, safe=True)["displacement"][0] for _ in range(100)]))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_station_estop_latches_until_reset():
    s = Station(failsafe_current_a=0.1)
    for _ in range(100):
        s.step(2e-3, 1.0)
    m = s.step(2e-3, 1.0, estop=True)
    assert m["status"][0] & Status.ESTOP and m["status"][0] & Status.SAFE_STATE
    for _ in range(200):
        m = s.step(0.02, 1.0, safe=False, estop=False)  # latched
        assert m["status"][0] & Status.ESTOP and m["status"][0] & Status.SAFE_STATE
    assert m["displacement"][0] == pytest.approx(2e-3, abs=1e-9)
    assert m["current"][0] == pytest.approx(0.1, abs=1e-12)
    assert s.reset()["status"][0] == 0 and not s.st.estop
    for _ in range(300):
        m = s.step(0.02, 1.0)
    assert m["status"][0] == 0
    assert m["displacement"][0] == pytest.approx(0.02, abs=1e-12)
