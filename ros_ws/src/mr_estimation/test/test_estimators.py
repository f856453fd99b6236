"""The state estimators (mr_estimation.estimators) on a true passive quarter car run offline.

The truth is the engine's passive quarter car (Table 5-2 plant, C_p = 2 kNs/m viscous damper) on the
Table 5-3 motorway at 70 mph, 30 s at h = 1 ms; the measurements are synthesised here from it,
independently of the sensor block: the accelerometer's specific force with a 25 mg offset and the ADXL355's
white noise (25 ug/sqrt(Hz) to Nyquist), band-limited to 250 Hz (the first-order Tustin low-pass at ODR/4:
the two-tap mean) and quantised to its 3.9 ug LSB; the travel with a 0.5 mm offset and 1 um/sqrt(Hz), a
200 Hz low-pass and 12-bit quantisation over +-0.1 m.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are
from scipy.signal import lfilter, lfilter_zi

from mr_controllers.controller import Controller
from mr_core import kernels
from mr_core.block import ParameterError
from mr_damper_model.dynamic_damper import MRDamper
from mr_damper_model.viscous_damper import ViscousDamper
from mr_estimation.estimators import (
    ACCEL_RANGE,
    ESTIMATES,
    FAULT_NAMES,
    FAULT_TOPIC,
    INPUTS,
    OUTPUTS,
    FilteredIntegration,
    G,
    QuarterCarKalman,
    discretise,
    kalman_design,
)
from mr_sim.engine import simulate
from mr_sim.graph import Graph, Node
from road_profile.psd_road import PsdRoad
from suspension_plant.quarter_car import QuarterCar

H = 1e-3
DURATION = 30.0
SETTLE = 5.0
BIAS = 0.025 * G  # 25 mg accelerometer offset
OFFSET = 0.5e-3  # travel sensor offset [m]
ACCEL_DENSITY, ACCEL_BANDWIDTH = 25e-6 * G, 250.0  # m/s^2/sqrt(Hz), Hz
ACCEL_LSB = G / 256000.0  # 3.9 ug
TRAVEL_DENSITY, TRAVEL_BANDWIDTH = 1e-6, 200.0
TRAVEL_LSB = 0.2 / 4096  # 12 bit over +-0.1 m
TRUE = {"estimator/body_velocity": "plant/body_velocity", "estimator/wheel_velocity": "plant/wheel_velocity",
        "estimator/damper_velocity": "damper/velocity"}
needs_numba = pytest.mark.skipif(not kernels.ENABLED, reason="numba is not importable or MRS_NUMBA=0")


# ------------------------------------------------------------------------------------------------ fixtures
def quarter_car_run(damper, damper_params: dict, controller_params: dict, duration: float = DURATION) -> dict:
    """A true quarter car on the motorway: road (source), plant (pacer), damper, controller; the histories."""
    graph = Graph({
        "road": Node(PsdRoad, {"profile": "motorway"}, "source"),
        "plant": Node(QuarterCar, {}, "pacer"),
        "damper": Node(damper, damper_params),
        "controller": Node(Controller, controller_params),
    }, h=H, steps=int(round(duration / H)))
    return simulate(graph, keep="all").series


@pytest.fixture(scope="module")
def truth() -> dict[str, np.ndarray]:
    """The passive quarter car: the C_p = 2 kNs/m viscous damper."""
    return quarter_car_run(ViscousDamper, {"C_p": 2000.0}, {"strategy": "passive"})


def band_limit(x: np.ndarray, bandwidth_hz: float) -> np.ndarray:
    """A sensor's first-order low-pass, Tustin prewarped at its bandwidth, started at the steady state of x[0]."""
    k = np.tan(np.pi * bandwidth_hz * H)
    b, a = np.array([k, k]) / (1.0 + k), np.array([1.0, -(1.0 - k) / (1.0 + k)])
    return lfilter(b, a, x, zi=lfilter_zi(b, a) * x[0])[0]


def synthesise(truth, seed=1, bias=BIAS, offset=OFFSET, noise=True) -> dict[str, np.ndarray]:
    """The sensor samples of the true run: ``{topic: (steps,)}`` (``noise=False``: no noise, no quantisation)."""
    rng = np.random.default_rng(seed)
    steps = truth["plant/body_acceleration"].size
    white = np.sqrt(0.5 / H) if noise else 0.0  # a density to Nyquist as the std of a sample
    f = truth["plant/body_acceleration"] + G + bias + rng.normal(0.0, 1.0, steps) * ACCEL_DENSITY * white
    travel = truth["plant/suspension_travel"] + offset + rng.normal(0.0, 1.0, steps) * TRAVEL_DENSITY * white
    f, travel = band_limit(f, ACCEL_BANDWIDTH), band_limit(travel, TRAVEL_BANDWIDTH)
    if noise:
        f = np.round(f / ACCEL_LSB) * ACCEL_LSB
        travel = np.round(travel / TRAVEL_LSB) * TRAVEL_LSB
    return {"sensors/body_imu": f, "sensors/suspension_travel": travel, "damper/force": truth["damper/force"]}


@pytest.fixture(scope="module")
def measured(truth):
    return synthesise(truth)


def columns(samples: dict, n: int) -> dict[str, np.ndarray]:
    """``(steps,)`` samples of every element -> ``(steps, n)``; ``(steps, n)`` stays."""
    return {t: np.broadcast_to(np.asarray(v, dtype=float).reshape(len(v), -1), (len(v), n)) for t, v in samples.items()}


def run_numpy(block, samples: dict, h=H, start=0, stop=None) -> dict[str, np.ndarray]:
    """Fire ``block`` through its numpy ``output`` and ``step``: the outputs ``{topic: (steps, n)}``."""
    u = columns(samples, block.n)
    stop = len(u[INPUTS[0]]) if stop is None else stop
    out = {t: np.empty((stop - start, block.n)) for t in OUTPUTS}
    for k in range(start, stop):
        now = {t: u[t][k] for t in INPUTS}
        for t, v in block.output(now, h).items():
            out[t][k - start] = v
        assert block.step(now, h) == {}
    return out


def run_kernel(block, samples: dict, h=H, start=0, stop=None) -> dict[str, np.ndarray]:
    """The same through the block's compiled output and step kernels."""
    u = columns(samples, block.n)
    stop = len(u[INPUTS[0]]) if stop is None else stop
    step, output = block.kernel(h), block.output_kernel(h)
    fs, fo = step.fn.compiled, output.fn.compiled
    ins = tuple(np.zeros(block.n) for _ in INPUTS)
    outs = tuple(np.zeros(block.n) for _ in OUTPUTS)
    out = {t: np.empty((stop - start, block.n)) for t in OUTPUTS}
    for k in range(start, stop):
        for arr, t in zip(ins, INPUTS):
            arr[:] = u[t][k]
        fo(output.state, ins, outs, h)
        for t, v in zip(OUTPUTS, outs):
            out[t][k - start] = v
        fs(step.state, ins, (), h)
    return out


def error_pct(est: dict, truth: dict, skip: float = SETTLE) -> dict[str, np.ndarray]:
    """RMS error of each estimate after ``skip`` s, in % of the true signal's RMS there (per batch element)."""
    k = int(round(skip / H))
    out = {}
    for t, true_topic in TRUE.items():
        true = truth[true_topic][k:, None]
        out[t] = 100.0 * np.sqrt(np.mean((est[t][k:] - true) ** 2, axis=0)) / np.sqrt(np.mean(true**2))
    return out


@pytest.fixture(scope="module")
def estimates(measured):
    """Both estimators over the motorway run (numpy path), and the blocks afterwards."""
    blocks = {"fi": FilteredIntegration(), "kf": QuarterCarKalman()}
    for b in blocks.values():
        b.reset({})
    return {name: (b, run_numpy(b, measured)) for name, b in blocks.items()}


# ------------------------------------------------------------------------------------------------ accuracy
def test_kalman_beats_filtered_integration_on_the_motorway(truth, estimates):
    """Body velocity RMS error after 5 s: the Kalman filter under 10 % (measured 8.6 %; wheel 10.8 %, damper 9.5 %),
    the filtered integration under 45 % (40.1 %; wheel 38.9 %, damper 27.3 %: its 0.1 Hz high-pass removes the
    body's sub-hertz heave, which this road has plenty of), and the Kalman filter better on every estimate."""
    err = {name: error_pct(est, truth) for name, (_, est) in estimates.items()}
    for name, e in err.items():
        print(name, {t.split("/")[1]: round(float(v[0]), 2) for t, v in e.items()})
    kf, fi = err["kf"], err["fi"]
    assert kf["estimator/body_velocity"][0] < 10.0
    assert fi["estimator/body_velocity"][0] < 45.0
    assert kf["estimator/wheel_velocity"][0] < 13.0
    assert kf["estimator/damper_velocity"][0] < 12.0
    for t in ESTIMATES:
        assert kf[t][0] < fi[t][0], t
    # the estimates are consistent: wheel = body - damper
    for _, est in estimates.values():
        np.testing.assert_allclose(est["estimator/wheel_velocity"],
                                   est["estimator/body_velocity"] - est["estimator/damper_velocity"], atol=1e-15)


def test_no_false_fault_on_the_clean_run(estimates):
    """30 s of a live sensor on the motorway: no stuck, saturated or dropout detection, every estimate finite."""
    for block, est in estimates.values():
        assert block.fault.tolist() == [0] and block.fault_step.tolist() == [-1] and np.isnan(block.fault_time[0])
        assert block.fault_name == ("none",)
        assert np.array_equal(est[FAULT_TOPIC], np.zeros_like(est[FAULT_TOPIC]))
        assert all(np.isfinite(v).all() for v in est.values())


# ------------------------------------------------------------------------------------------------ phase
def phasor(t: np.ndarray, x: np.ndarray, w: float) -> complex:
    """Least-squares ``x = Re(c e^{jwt}) + const`` over ``t``: the complex amplitude ``c``."""
    basis = np.stack([np.cos(w * t), -np.sin(w * t), np.ones_like(t)], axis=1)
    (a, b, _), *_ = np.linalg.lstsq(basis, x, rcond=None)
    return complex(a, b)


def test_filtered_integration_phase_against_theory():
    """Sines at the body mode (1.27 Hz) and the wheel hop (12.3 Hz), one per batch element, with the accelerometer
    offset and the travel offset added: the body velocity leads the true one by ``atan2(2 zeta w_c w, w^2 - w_c^2)``
    and the damper velocity lags the true extension rate by ``atan(w tau)`` (module docstring), to 0.02 deg;
    the gains as the theory too."""
    freqs = np.array([1.27, 12.3])
    w = 2.0 * np.pi * freqs
    t = np.arange(int(round(30.0 / H))) * H
    accel, travel = 1.0, 2e-3  # amplitudes: m/s^2, m
    samples = {"sensors/body_imu": G + BIAS + accel * np.sin(np.outer(t, w)),
               "sensors/suspension_travel": OFFSET + travel * np.sin(np.outer(t, w)),
               "damper/force": np.zeros((t.size, 2))}
    block = FilteredIntegration()
    block.reset({}, batch=2)
    est = run_numpy(block, samples)
    p = block.params
    wc, zeta, tau = 2.0 * np.pi * p["highpass_hz"], p["highpass_zeta"], 1.0 / (2.0 * np.pi * p["travel_lowpass_hz"])
    lead = np.degrees(np.arctan2(2.0 * zeta * wc * w, w**2 - wc**2))
    gain_b = w**2 / np.abs(wc**2 - w**2 + 2j * zeta * wc * w)
    lag = np.degrees(np.arctan(w * tau))
    gain_d = 1.0 / np.sqrt(1.0 + (w * tau) ** 2)
    np.testing.assert_allclose(lead, [6.39, 0.659], atol=0.005)  # the docstring's numbers
    np.testing.assert_allclose(lag, [2.42, 22.3], atol=0.05)
    last = t >= 20.0  # the 0.1 Hz high-pass has settled (time constant 2.25 s)
    for i in range(2):
        body = phasor(t[last], est["estimator/body_velocity"][last, i], w[i])
        body_true = phasor(t[last], -accel / w[i] * np.cos(w[i] * t[last]), w[i])
        damper = phasor(t[last], est["estimator/damper_velocity"][last, i], w[i])
        damper_true = phasor(t[last], travel * w[i] * np.cos(w[i] * t[last]), w[i])
        got_lead, got_lag = np.degrees(np.angle(body / body_true)), -np.degrees(np.angle(damper / damper_true))
        print(f"{freqs[i]} Hz: body lead {got_lead:.4f} deg (theory {lead[i]:.4f}), damper lag {got_lag:.4f} deg "
              f"(theory {lag[i]:.4f})")
        assert got_lead == pytest.approx(lead[i], abs=0.02)
        assert got_lag == pytest.approx(lag[i], abs=0.02)
        assert abs(body / body_true) == pytest.approx(gain_b[i], rel=1e-3)
        assert abs(damper / damper_true) == pytest.approx(gain_d[i], rel=1e-3)


# ------------------------------------------------------------------------------------------------ bias
def test_filtered_integration_rejects_bias_and_offset_exactly(truth):
    """A linear filter started at the steady state of its first sample: a constant accelerometer offset and travel
    offset change nothing at all (to rounding)."""
    clean = synthesise(truth, noise=False, bias=0.0, offset=0.0)
    biased = synthesise(truth, noise=False, bias=BIAS, offset=1e-3)
    stop = 5000
    a, b = FilteredIntegration(), FilteredIntegration()
    a.reset({})
    b.reset({})
    ea, eb = run_numpy(a, clean, stop=stop), run_numpy(b, biased, stop=stop)
    for t in ESTIMATES:
        np.testing.assert_allclose(eb[t], ea[t], atol=1e-9)


def steady_filter(phi, qd, hm, r):
    """A steady-state Kalman filter: the DC gain of its posterior from the measurements (accelerometer minus g,
    travel; the force 0) and its slowest closed-loop time constant [s]."""
    p = solve_discrete_are(phi.T, hm.T, qd, r)
    gain = p @ hm.T @ np.linalg.inv(hm @ p @ hm.T + r)
    eye = np.eye(phi.shape[0])
    closed = phi @ (eye - gain @ hm)
    dc = (eye - gain @ hm) @ np.linalg.solve(eye - closed, phi @ gain) + gain
    return dc, float(np.max(-H / np.log(np.maximum(np.abs(np.linalg.eigvals(closed)), 1e-300))))


@pytest.mark.parametrize("force_uncertainty", [10.0, 0.0])
def test_why_the_bias_and_offset_states(force_uncertainty):
    """The filter's velocity estimates have zero DC gain from the measurements (a constant accelerometer offset and
    travel offset are explained as bias and offset, not as motion); the same filter without the bias and offset
    states turns a 25 mg offset into metres per second of body velocity and a 1 mm travel offset into a sizeable
    fraction of the body's velocity (0.045 m/s rms on the motorway), and on the exact model (no force uncertainty)
    it has a closed-loop mode of minutes and both offsets give metres per second."""
    block = QuarterCarKalman()
    block.reset({"force_uncertainty": force_uncertainty})
    phi, _, hm, _, qd, r, _, _ = discretise(H, tuple(float(v) for v in block._sets[0]))
    dc, tau = steady_filter(phi, qd, hm, r)
    keep = [0, 1, 2, 3, 4, 7, 8]  # without b (5) and o (6): nothing else depends on them
    dc5, tau5 = steady_filter(phi[np.ix_(keep, keep)], qd[np.ix_(keep, keep)], hm[:, keep], r)
    print(f"force uncertainty {force_uncertainty} N: slowest mode {tau:.1f} s; without b and o: {tau5:.1f} s, "
          f"1 mm offset -> v_c {dc5[1, 1] * 1e-3:.3f} m/s, 25 mg -> {dc5[1, 0] * BIAS:.2f} m/s")
    assert np.abs(dc[[1, 3]]).max() < 1e-8  # v_c, v_w per m/s^2 and per m
    np.testing.assert_allclose(dc[5:7], np.eye(2), atol=1e-8)  # the bias and the offset take it all
    assert tau < 60.0
    assert abs(dc5[1, 0] * BIAS) > 1.0  # m/s from a 25 mg offset
    assert abs(dc5[1, 1] * 1e-3) > (0.02 if force_uncertainty else 1.0)  # m/s from a 1 mm offset
    if not force_uncertainty:
        assert tau5 > 100.0


def test_kalman_rejects_bias_and_offset(truth):
    """On the motorway run without noise: the filter's bias and offset estimates converge to the 25 mg and 1 mm
    added, and the body velocity estimate is as good as without them."""
    clean = synthesise(truth, noise=False, bias=0.0, offset=0.0)
    biased = synthesise(truth, noise=False, bias=BIAS, offset=1e-3)
    both = {t: np.stack([clean[t], biased[t]], axis=1) for t in INPUTS}
    block = QuarterCarKalman()
    block.reset({}, batch=2)
    est = (run_kernel if kernels.ENABLED else run_numpy)(block, both)
    state = block.state
    print("bias", state["accel_bias"], "offset", state["travel_offset"], error_pct(est, truth))
    assert state["accel_bias"][1] - state["accel_bias"][0] == pytest.approx(BIAS, abs=2e-3)
    assert state["travel_offset"][1] - state["travel_offset"][0] == pytest.approx(1e-3, abs=3e-5)
    err = error_pct(est, truth)["estimator/body_velocity"]
    assert err[1] < 10.0 and abs(err[1] - err[0]) < 2.0
    k = int(round(SETTLE / H))
    diff = est["estimator/body_velocity"][k:, 1] - est["estimator/body_velocity"][k:, 0]
    assert np.sqrt(np.mean(diff**2)) < 0.1 * np.sqrt(np.mean(truth["plant/body_velocity"][k:] ** 2))


def test_kalman_with_a_switching_mr_damper():
    """The MR damper at a constant 1 A (forces of +-1 kN reversing with the extension rate; the plant's true force is
    the known input).  With the sensors' band limits modelled (the default) the wheel and damper velocities stay
    accurate; with them left out (the estimator's bandwidths at Nyquist, the sensors filtering as before) the half-
    sample lag of the accelerometer's two-tap mean at every force reversal doubles the damper velocity error, and
    without the default force uncertainty either it ruins the wheel and damper velocities."""
    truth = quarter_car_run(MRDamper, {}, {"strategy": "open_loop", "I_ol": 1.0}, duration=15.0)
    samples = columns(synthesise(truth), 3)
    block = QuarterCarKalman()
    block.reset({"accel_bandwidth_hz": np.array([ACCEL_BANDWIDTH, 1e9, 1e9]),
                 "travel_bandwidth_hz": np.array([TRAVEL_BANDWIDTH, 1e9, 1e9]),
                 "force_uncertainty": np.array([10.0, 10.0, 0.0])})
    est = (run_kernel if kernels.ENABLED else run_numpy)(block, samples)
    err = error_pct(est, truth)
    print("MR damper at 1 A, force rms", np.std(truth["damper/force"]), {t: np.round(v, 1) for t, v in err.items()})
    body, wheel, damper = (err[t] for t in ESTIMATES)
    assert body[0] < 10.0 and wheel[0] < 10.0 and damper[0] < 20.0
    assert damper[1] > 1.5 * damper[0]
    assert wheel[2] > 50.0 and damper[2] > 50.0


# ------------------------------------------------------------------------------------------------ kernels
@needs_numba
@pytest.mark.parametrize("cls", [FilteredIntegration, QuarterCarKalman])
def test_kernel_equals_numpy_and_shares_state(cls, measured):
    """The compiled output/step kernels give the numpy path's estimates (FI bit-identical, Kalman to ~1e-14), and
    after a compiled stretch the numpy step continues from the state the kernels left."""
    steps, half = 4000, 2000
    a, b = cls(), cls()
    a.reset({})
    b.reset({})
    want = run_numpy(a, measured, stop=steps)
    got = {t: np.concatenate([x, y]) for (t, x), y in zip(
        run_kernel(b, measured, stop=half).items(), run_numpy(b, measured, start=half, stop=steps).values())}
    for t in ESTIMATES:
        scale = np.abs(want[t]).max()
        np.testing.assert_allclose(got[t], want[t], rtol=1e-12, atol=1e-12 * scale, err_msg=t)
        print(cls.NAME, t, "max |kernel - numpy| / max|x| =", np.abs(got[t] - want[t]).max() / scale)
    assert np.array_equal(got[FAULT_TOPIC], want[FAULT_TOPIC])
    np.testing.assert_allclose(b._x, a._x, rtol=1e-12, atol=1e-14)
    assert np.array_equal(b._k, a._k) and np.array_equal(b.fault, a.fault)


@pytest.mark.parametrize(("cls", "params"), [
    (FilteredIntegration, {"highpass_hz": [0.05, 0.1, 0.2], "travel_lowpass_hz": [20.0, 30.0, 60.0]}),
    (QuarterCarKalman, {"M_c": [280.0, 300.0, 320.0], "accel_noise_std": [3e-3, 5e-3, 8e-3], "start_s": [0.5, 1.0, 0.0],
                        "stuck_samples": [20, 20, 3]}),
], ids=["filtered_integration", "kalman"])
def test_batch_equals_single_runs(cls, params, measured):
    """A batch of 3 parameter sets gives each single run's estimates (the third Kalman element, with a 3-sample stuck
    threshold on a signal whose first samples repeat, faults on its own)."""
    steps = 1500
    samples = {t: v[:steps].copy() for t, v in measured.items()}
    samples["sensors/body_imu"][:3] = samples["sensors/body_imu"][0]  # repeats: stuck for stuck_samples = 3
    batch = cls()
    batch.reset({k: np.array(v) for k, v in params.items()})
    assert batch.n == 3
    est = run_numpy(batch, samples)
    for i in range(3):
        single = cls()
        single.reset({k: v[i] for k, v in params.items()})
        one = run_numpy(single, samples)
        for t in OUTPUTS:
            np.testing.assert_allclose(est[t][:, i], one[t][:, 0], rtol=1e-12, atol=1e-15, err_msg=f"{i} {t}")
        assert batch.fault[i] == single.fault[0]
    assert batch.fault.tolist() == ([0, 0, 1] if cls is QuarterCarKalman else [0, 0, 0])


# ------------------------------------------------------------------------------------------------ plausibility
K0 = 3000  # the fault appears at step K0


def faulted(measured, kind: str) -> dict[str, np.ndarray]:
    """3500 samples of the motorway run with a fault of the accelerometer from step K0 on."""
    samples = {t: v[:3500].copy() for t, v in measured.items()}
    f = samples["sensors/body_imu"]
    if kind == "stuck":
        f[K0:] = f[K0 - 1]  # holds its last value
    elif kind == "saturated":
        f[K0:] = ACCEL_RANGE  # pinned at +range
    elif kind == "dropout":
        f[K0:K0 + 5] = np.nan  # a few samples lost, then back
    elif kind == "zeros":
        f[K0:] = 0.0  # a dead interface reads zeros (the sensor block's dropout)
    elif kind == "clip":
        f[K0:K0 + 5] = ACCEL_RANGE  # a pothole clipping 5 samples: not a fault
    return samples


@pytest.mark.parametrize("cls", [FilteredIntegration, QuarterCarKalman])
@pytest.mark.parametrize(("kind", "code", "within"), [
    ("stuck", 1, 20), ("saturated", 2, 10), ("dropout", 3, 1), ("zeros", 3, 1), ("clip", 0, 0)])
def test_plausibility_faults(cls, kind, code, within, measured):
    """Each fault is detected within its sample count (stuck_samples 20, saturation_samples 10, dropout at once: a
    NaN or the zeros of a dead interface), latched, and from then on every estimate is 0 (withheld) and sensor_fault
    the code while the filter state stays finite; a short clip is no fault.  The kernels agree (same fault, step,
    outputs)."""
    samples = faulted(measured, kind)
    block = cls()
    block.reset({})
    est = run_numpy(block, samples)
    assert FAULT_NAMES[block.fault[0]] == FAULT_NAMES[code]
    assert np.all(np.isfinite(block._x))
    if code == 0:
        assert block.fault_step[0] == -1 and all(np.isfinite(v).all() for v in est.values())
        return
    step = int(block.fault_step[0])
    assert K0 <= step < K0 + within, step
    assert block.fault_time[0] == pytest.approx(step * H)
    for t in ESTIMATES:
        assert np.isfinite(est[t][:step]).all() and np.all(est[t][step:] == 0.0), t
    assert np.all(est[FAULT_TOPIC][:step] == 0.0) and np.all(est[FAULT_TOPIC][step:] == code)
    frozen = block._x.copy()
    run_numpy(block, {t: v[-10:] for t, v in measured.items()})  # good samples again: still latched
    assert block.fault[0] == code and np.array_equal(block._x, frozen)
    block.reset({})
    assert block.fault[0] == 0 and block.fault_step[0] == -1
    if kernels.ENABLED:
        compiled = cls()
        compiled.reset({})
        got = run_kernel(compiled, samples)
        assert compiled.fault[0] == code and compiled.fault_step[0] == step
        assert compiled.fault_time[0] == pytest.approx(step * H)
        for t in OUTPUTS:
            np.testing.assert_allclose(got[t], est[t], rtol=1e-12, atol=1e-15)


def test_dropout_of_travel_and_force(measured):
    """A non-finite travel is a dropout for both blocks; a non-finite damper force for the Kalman filter only (the
    filtered integration does not use it)."""
    samples = {t: v[:200].copy() for t, v in measured.items()}
    samples["damper/force"][100] = np.inf
    for cls, code in ((FilteredIntegration, 0), (QuarterCarKalman, 3)):
        block = cls()
        block.reset({})
        run_numpy(block, samples)
        assert block.fault[0] == code
    samples["sensors/suspension_travel"][50] = np.nan
    for cls in (FilteredIntegration, QuarterCarKalman):
        block = cls()
        block.reset({})
        run_numpy(block, samples)
        assert block.fault[0] == 3 and block.fault_step[0] == 50


# ------------------------------------------------------------------------------------------------ interface
def test_declarations():
    """Direct-feedthrough outputs, the damper force a feedback input, and what each output depends on."""
    for cls in (FilteredIntegration, QuarterCarKalman):
        assert cls.INPUTS == ("sensors/body_imu", "sensors/suspension_travel", "damper/force")
        assert cls.OUTPUTS == ("estimator/body_velocity", "estimator/wheel_velocity", "estimator/damper_velocity",
                               "estimator/sensor_fault")
        assert cls.FEEDTHROUGH == cls.OUTPUTS and cls.FEEDBACK == ("damper/force",)
        out = cls().reset({}, batch=2)
        assert set(out) == set(cls.OUTPUTS) and all(np.array_equal(v, np.zeros(2)) for v in out.values())
        for spec in cls.PARAMS:
            assert spec.description and (spec.kind != "float" or (spec.lo is not None and spec.hi is not None))
            assert spec.batchable
    assert "damper/force" not in FilteredIntegration.depends_on("estimator/body_velocity")
    assert "damper/force" in QuarterCarKalman.depends_on("estimator/body_velocity")


def test_output_does_not_change_state(measured):
    block = QuarterCarKalman()
    block.reset({})
    run_numpy(block, measured, stop=100)
    before = (block._x.copy(), block._k.copy(), block._last.copy())
    now = {t: measured[t][100:101] for t in INPUTS}
    first, second = block.output(now, H), block.output(now, H)
    assert all(np.array_equal(first[t], second[t]) for t in OUTPUTS)
    assert all(np.array_equal(a, b) for a, b in zip(before, (block._x, block._k, block._last)))


def test_design_is_cached_and_gain_converges():
    """One design per step and parameter set; the tabulated gain starts from the initial covariance and tends to the
    DARE gain."""
    block = QuarterCarKalman()
    block.reset({})
    block.prepare(H)
    values = tuple(float(v) for v in block._sets[0])
    phi, gam, hm, dm, k_inf, table = kalman_design(H, values)
    assert kalman_design(H, values)[5] is table  # cached
    assert table.shape == (30000, 9, 2)
    early, late = np.abs(table[0] - k_inf).max(), np.abs(table[-1] - k_inf).max()
    assert late < 0.1 * early


@pytest.mark.parametrize(("cls", "params"), [
    (FilteredIntegration, {"highpass_hz": 0.0}),
    (FilteredIntegration, {"highpass_hz": -0.1}),
    (FilteredIntegration, {"travel_lowpass_hz": np.nan}),
    (FilteredIntegration, {"stuck_samples": 1}),
    (FilteredIntegration, {"stuck_samples": 2.5}),
    (FilteredIntegration, {"saturation_samples": 0}),
    (FilteredIntegration, {"highpas_hz": 0.1}),
    (QuarterCarKalman, {"M_c": -300.0}),
    (QuarterCarKalman, {"K": [2e4, 0.0]}),
    (QuarterCarKalman, {"accel_noise_std": 0.0}),
    (QuarterCarKalman, {"road_waviness": 7.0}),
    (QuarterCarKalman, {"speed": "fast"}),
    (QuarterCarKalman, {"start_s": -1.0}),
    (QuarterCarKalman, {"M_c": [300.0, 310.0], "K": [2e4, 2e4, 2e4]}),
])
def test_bad_parameters_are_refused(cls, params):
    with pytest.raises(ParameterError):
        cls().reset(params)


def test_too_long_gain_table_is_refused():
    block = QuarterCarKalman()
    block.reset({"start_s": 3600.0})
    with pytest.raises(ParameterError, match="start_s"):
        block.prepare(1e-4)
