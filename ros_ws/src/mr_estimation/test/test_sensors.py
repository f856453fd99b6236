"""The ECU's sensors (mr_estimation.sensors.SensorSuite) against their parameters.

Statistics (white noise level and spectrum, bias, drift growth, quantisation error) are checked with
tolerances from sampling statistics over many batch elements; the filter against its design (-3 dB and -45
degrees at the bandwidth); saturation, gravity (REP 145) and the three accelerometer faults exactly; the numpy
block and its numba kernels bit for bit, directly and through the offline engine.
"""

import numpy as np
import pytest
from scipy import signal

from mr_core import kernels
from mr_core.block import Block, ParameterError
from mr_estimation.sensors import ADXL355_LSB, G0, SensorSuite
from mr_sim import engine
from mr_sim.graph import Graph, Node

needs_numba = pytest.mark.skipif(not kernels.ENABLED, reason="numba is not importable or MRS_NUMBA=0")

H = 1e-3
IMU, TRAVEL = SensorSuite.OUTPUTS
#: No noise, bias, filter or quantisation: the sensor reads the specific force and the travel exactly.
IDEAL = {"accel_noise_density": 0.0, "accel_drift": 0.0, "accel_offset": 0.0, "accel_bandwidth_hz": 1e9,
         "accel_resolution": 0.0, "travel_noise_density": 0.0, "travel_drift": 0.0, "travel_offset": 0.0,
         "travel_bandwidth_hz": 1e9, "travel_resolution": 0.0}


def sensors(params=None, batch=None) -> SensorSuite:
    block = SensorSuite()
    block.reset(params, batch)
    return block


def run_numpy(block: SensorSuite, acc, travel, h=H) -> dict:
    """Drive ``block`` with the numpy ``output`` then ``step`` per step; ``acc``, ``travel``: ``(steps, n)``."""
    out = {IMU: np.empty(acc.shape), TRAVEL: np.empty(acc.shape)}
    for k in range(acc.shape[0]):
        ins = {"plant/body_acceleration": acc[k], "plant/suspension_travel": travel[k]}
        now = block.output(ins, h)
        assert block.step(ins, h) == {}
        for t in out:
            out[t][k] = now[t]
    return out


def run_kernel(block: SensorSuite, acc, travel, h=H) -> dict:
    """As :func:`run_numpy` through the compiled output and step kernels (numba) on the block's state."""
    acc, travel = np.ascontiguousarray(acc, dtype=float), np.ascontiguousarray(travel, dtype=float)
    ko, ks = block.output_kernel(h), block.kernel(h)
    fo, fs = ko.fn.compiled, ks.fn.compiled
    out = np.empty((2, *acc.shape))
    for k in range(acc.shape[0]):
        ins = (acc[k], travel[k])
        fo(ko.state, ins, (out[0, k], out[1, k]), h)
        fs(ks.state, ins, (), h)
    return {IMU: out[0], TRAVEL: out[1]}


def rest(steps, n):
    return np.zeros((steps, n)), np.zeros((steps, n))


def run(block, acc, travel, h=H):
    """The fast path where there is one (the kernels; bit-identical to numpy, test_numpy_equals_kernels)."""
    return (run_kernel if kernels.ENABLED else run_numpy)(block, acc, travel, h)


def fit_sine(y, f, h, start=0):
    """Gain and phase (rad) of ``y`` (samples ``start``, ``start + 1``, ...) against ``sin(2 pi f k h)`` by least
    squares."""
    t = (start + np.arange(y.size)) * h
    basis = np.stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones_like(t)], axis=1)
    s, c, _ = np.linalg.lstsq(basis, y, rcond=None)[0]
    return np.hypot(s, c), np.arctan2(c, s)


# --- noise ---------------------------------------------------------------------------------------------------------

def test_white_noise_std_without_filter():
    """Filter off (bandwidth above Nyquist), no quantisation: per-sample std = density sqrt(1 / (2 h))."""
    n, steps = 64, 2000
    params = {**IDEAL, "accel_noise_density": 3e-3, "travel_noise_density": 2e-5, "seed": 4}
    block = sensors(params, n)
    std = block.noise_std(H)
    assert std[IMU] == pytest.approx(np.full(n, 3e-3 * np.sqrt(0.5 / H)), rel=1e-15)
    assert std[TRAVEL] == pytest.approx(np.full(n, 2e-5 * np.sqrt(0.5 / H)), rel=1e-15)
    assert block.output_noise_std(H)[IMU] == pytest.approx(std[IMU], rel=1e-15)  # no filter: no variance gain
    out = run(block, *rest(steps, n))
    tol = 4.5 * np.sqrt(1.0 / (2 * n * steps))  # relative std of a sample std
    assert np.std(out[IMU] - G0) == pytest.approx(3e-3 * np.sqrt(0.5 / H), rel=tol)
    assert np.std(out[TRAVEL]) == pytest.approx(2e-5 * np.sqrt(0.5 / H), rel=tol)
    lag1 = np.mean((out[IMU][1:] - G0) * (out[IMU][:-1] - G0)) / np.var(out[IMU])
    assert abs(lag1) < 4.5 / np.sqrt(n * steps)  # white: the samples are uncorrelated


def test_filtered_noise_variance_and_psd():
    """With the default filters: the per-sample variance sigma^2 K/(1+K) (output_noise_std), and the one-sided
    PSD (Welch) density^2 |H(f)|^2, i.e. density^2 in the pass band."""
    n, steps = 16, 2**14
    params = {"accel_drift": 0.0, "accel_resolution": 0.0, "travel_drift": 0.0, "travel_resolution": 0.0, "seed": 9}
    block = sensors(params, n)
    density = {IMU: 25e-6 * G0, TRAVEL: 1e-6}
    expected = block.output_noise_std(H)
    k250 = np.tan(np.pi * 250 * H)  # the ADXL355's 250 Hz at h = 1 ms: K = 1, variance gain 1/2
    assert expected[IMU] == pytest.approx(np.full(n, 25e-6 * G0 * np.sqrt(0.5 / H) * np.sqrt(k250 / (1 + k250))))
    out = run(block, *rest(steps, n))
    out = {IMU: out[IMU] - (G0 + 25e-3 * G0), TRAVEL: out[TRAVEL] - 5e-4}
    f = np.fft.rfftfreq(1024, H)
    gain = {t: np.abs(r[0]) ** 2 for t, r in block.frequency_response(f, H).items()}
    tol_var = 4.5 * np.sqrt(2.0 / (n * steps)) * 2  # relative std of a variance estimate (x2: correlated samples)
    for t in (IMU, TRAVEL):
        assert np.var(out[t]) == pytest.approx(expected[t][0] ** 2, rel=tol_var)
        f, pxx = signal.welch(out[t].T, fs=1 / H, nperseg=1024)
        pxx = pxx.mean(axis=0)
        band = (f > 5.0) & (f < 150.0)  # pass band (|H|^2 > 0.5 there) and away from DC
        level = np.mean(pxx[band] / gain[t][band])
        segments = n * (2 * steps // 1024 - 1)  # Welch's half-overlapping segments, each bin chi^2
        assert level == pytest.approx(density[t] ** 2, rel=4.5 / np.sqrt(segments * band.sum() / 2))
        low = (f > 2.0) & (f < 40.0)  # |H| ~ 1 well below the bandwidth: the density itself
        assert np.mean(pxx[low]) == pytest.approx(density[t] ** 2, rel=0.1)
    # the zero at Nyquist suppresses the top of the band
    assert gain[IMU][-1] < 1e-20


# --- filter ---------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize(("fc", "h"), [(250.0, 1e-3), (30.0, 1e-3), (200.0, 2e-4), (2.0, 1e-2)])
def test_filter_minus_3db_and_45_degrees_at_the_bandwidth(fc, h):
    """A noise-free sine at bandwidth_hz: gain 1/sqrt(2) and phase -45 degrees, both channels, at any step
    (Tustin prewarped at the bandwidth); a tenth of the bandwidth passes with gain ~1."""
    params = {**IDEAL, "accel_bandwidth_hz": fc, "travel_bandwidth_hz": fc}
    periods = 40
    steps = int(round(2 * periods / (fc * h)))  # 2 x 40 periods: the first half settles the filter
    t = np.arange(steps) * h
    for f, gain_want, phase_want in ((fc, 1 / np.sqrt(2), -np.pi / 4), (fc / 10, None, None)):
        block = sensors(params)
        u = np.sin(2 * np.pi * f * t)[:, None]
        out = run(block, 3.0 * u, 0.02 * u, h)
        half = steps // 2
        response = block.frequency_response([f], h)
        for topic, amplitude, offset in ((IMU, 3.0, G0), (TRAVEL, 0.02, 0.0)):
            gain, phase = fit_sine(out[topic][half:, 0] - offset, f, h, half)
            gain /= amplitude
            if gain_want is not None:
                assert gain == pytest.approx(gain_want, rel=1e-9)
                assert phase == pytest.approx(phase_want, abs=1e-9)
            else:
                assert 0.99 < gain <= 1.0 and -0.11 < phase < 0.0
            assert gain == pytest.approx(np.abs(response[topic][0, 0]), rel=1e-9)
            assert phase == pytest.approx(np.angle(response[topic][0, 0]), abs=1e-9)


def test_no_filter_above_nyquist_and_no_start_up_transient():
    """A bandwidth at or above 1/(2h) passes the signal unchanged; at rest the filter starts in steady state."""
    t = np.arange(200) * H
    a = (5.0 * np.sin(2 * np.pi * 37 * t))[:, None]
    x = (0.03 * np.cos(2 * np.pi * 11 * t))[:, None]
    out = run(sensors({**IDEAL, "accel_bandwidth_hz": 500.0, "travel_bandwidth_hz": 1e9}), a, x)
    assert np.array_equal(out[IMU], a + G0) and np.array_equal(out[TRAVEL], x)
    still = run(sensors({"accel_noise_density": 0.0, "accel_drift": 0.0, "travel_noise_density": 0.0}), *rest(50, 1))
    assert np.all(still[IMU] == still[IMU][0]) and np.all(still[TRAVEL] == still[TRAVEL][0])


# --- bias, drift, gravity -------------------------------------------------------------------------------------------

def test_gravity_and_offset_at_rest():
    """REP 145: a resting accelerometer reads +g (plus its offset), one in free fall reads its offset only; the
    travel sensor reads its offset.  The reading at t0 (reset) is the same."""
    exact = run(sensors(IDEAL), *rest(10, 1))
    assert np.all(exact[IMU] == G0) and np.all(exact[TRAVEL] == 0.0)
    block = SensorSuite()
    at_rest = block.reset({"accel_noise_density": 0.0, "accel_drift": 0.0, "travel_noise_density": 0.0})
    lsb, lsb_t = ADXL355_LSB, 0.2 / 4096
    reading = run(block, *rest(10, 1))
    assert np.all(reading[IMU] == np.round((G0 + 25e-3 * G0) / lsb) * lsb) and at_rest[IMU][0] == reading[IMU][0, 0]
    assert np.all(reading[TRAVEL] == np.round(5e-4 / lsb_t) * lsb_t) and at_rest[TRAVEL][0] == reading[TRAVEL][0, 0]
    falling = run(sensors({**IDEAL, "accel_offset": 0.1}), np.full((10, 1), -G0), np.zeros((10, 1)))
    assert falling[IMU] == pytest.approx(0.1, abs=1e-15)


def test_mean_at_rest_is_g_plus_offset_with_noise():
    """With noise (default filter and LSB), no drift: the mean reading is g + offset within its sampling error."""
    n, steps = 32, 4000
    block = sensors({"accel_drift": 0.0, "accel_offset": 0.2, "accel_noise_density": 1e-3, "seed": 3,
                     "travel_resolution": 0.0}, n)  # (the travel noise, a third of an LSB, would not dither it)
    out = run(block, *rest(steps, n))
    white = block.noise_std(H)  # the standard error of the mean of a unit-DC-gain filter's output: white / sqrt(N)
    assert np.mean(out[IMU]) == pytest.approx(G0 + 0.2, abs=4.5 * white[IMU][0] / np.sqrt(n * steps))
    assert np.mean(out[TRAVEL]) == pytest.approx(5e-4, abs=4.5 * white[TRAVEL][0] / np.sqrt(n * steps))


def test_drift_variance_grows_as_drift_squared_t():
    """The bias random walk across 4000 batch elements: variance drift^2 t (the offset the mean), both channels."""
    n, steps = 4000, 1000
    drift_a, drift_t = 2e-2, 1e-4
    block = sensors({**IDEAL, "accel_drift": drift_a, "travel_drift": drift_t, "accel_offset": 0.3,
                     "accel_bandwidth_hz": 250.0, "seed": 11}, n)
    out = run(block, *rest(steps, n))
    tol = 4.5 * np.sqrt(2.0 / n)
    for k in (100, 400, 999):
        # at 250 Hz and h = 1 ms the filter is (u_k + u_k-1) / 2: variance drift^2 h (k - 3/4); unfiltered (the
        # travel sensor here) drift^2 h k
        assert np.var(out[IMU][k]) == pytest.approx(drift_a**2 * H * (k - 0.75), rel=tol)
        assert np.var(out[TRAVEL][k]) == pytest.approx(drift_t**2 * H * k, rel=tol)
        assert np.mean(out[IMU][k]) == pytest.approx(G0 + 0.3, abs=4.5 * drift_a * np.sqrt(H * k / n))
    assert out[IMU][0] == pytest.approx(np.full(n, G0 + 0.3), rel=1e-15)  # the walk starts at the offset


# --- quantisation, saturation ---------------------------------------------------------------------------------------

def test_quantisation_to_the_lsb():
    """Readings are integer multiples of the LSB; with noise much larger than the LSB the quantisation error is
    uniform: mean 0, variance LSB^2 / 12, never more than half an LSB."""
    n, steps = 16, 4000
    lsb_a, lsb_t = 1e-3, 1e-5
    base = {**IDEAL, "accel_noise_density": 1e-3, "travel_noise_density": 1e-5, "accel_bandwidth_hz": 250.0,
            "seed": 21}
    exact = run(sensors(base, n), *rest(steps, n))
    coarse = run(sensors({**base, "accel_resolution": lsb_a, "travel_resolution": lsb_t}, n), *rest(steps, n))
    for t, lsb in ((IMU, lsb_a), (TRAVEL, lsb_t)):
        codes = coarse[t] / lsb
        assert np.max(np.abs(codes - np.round(codes))) < 1e-9
        err = (coarse[t] - exact[t]).ravel()
        assert np.max(np.abs(err)) <= lsb / 2 * (1 + 1e-12)
        assert np.mean(err) == pytest.approx(0.0, abs=4.5 * lsb / np.sqrt(12 * err.size))
        assert np.var(err) == pytest.approx(lsb**2 / 12, rel=4.5 * np.sqrt(0.8 / err.size))
    default = run(sensors(batch=2), *rest(200, 2))
    for t, lsb in ((IMU, ADXL355_LSB), (TRAVEL, 0.2 / 4096)):
        assert np.max(np.abs(default[t] / lsb - np.round(default[t] / lsb))) < 1e-9


def test_saturation_at_the_range():
    """Beyond +-range the readings are pinned at +-range (2.048 g and 0.1 m by default, whole numbers of LSBs)."""
    rng_a = 2**19 * ADXL355_LSB
    assert rng_a == pytest.approx(2.048 * G0, rel=1e-15)
    a = np.array([[40.0], [-60.0], [5.0], [rng_a - G0 - 0.1]])
    x = np.array([[0.5], [-0.2], [0.05], [-0.0999]])
    block = sensors({"accel_noise_density": 0.0, "accel_drift": 0.0, "accel_offset": 0.0, "accel_bandwidth_hz": 1e9,
                     "travel_noise_density": 0.0, "travel_offset": 0.0, "travel_bandwidth_hz": 1e9})
    out = run(block, a, x)
    assert out[IMU][0, 0] == rng_a and out[IMU][1, 0] == -rng_a and out[TRAVEL][0, 0] == 0.1
    assert out[TRAVEL][1, 0] == -0.1
    assert abs(out[IMU][2, 0] - (5.0 + G0)) <= ADXL355_LSB / 2 and out[IMU][3, 0] < rng_a
    assert -0.1 < out[TRAVEL][3, 0] < -0.0999 + 0.2 / 4096
    noisy = run(sensors({"accel_noise_density": 0.05, "seed": 2}, 8), np.full((500, 8), 30.0), np.full((500, 8), 9.0))
    assert np.all(noisy[IMU] == rng_a) and np.all(noisy[TRAVEL] == 0.1)


# --- faults ---------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("fault", ["stuck", "saturated", "dropout"])
def test_accelerometer_faults(fault):
    """From accel_fault_at on (step 250 at 0.25 s): stuck holds the last sample before the onset, saturated reads
    +range, dropout exactly 0 (the interface reads zeros); before the onset, and on the travel channel throughout,
    the readings are the healthy sensor's, sample for sample."""
    n, steps, onset = 3, 600, 250
    t = np.arange(steps) * H
    a = np.stack([np.sin(2 * np.pi * 3 * t), 4 * np.sin(2 * np.pi * 7 * t), np.zeros(steps)], axis=1)
    x = 0.04 * np.cos(2 * np.pi * 2 * t)[:, None] * np.ones(n)
    healthy = run(sensors({"seed": 5}, n), a, x)
    at = np.array([0.25, 0.25 - 0.4 * H, 0.25 - 0.99 * H])  # all first faulty at step 250: k h >= at
    out = run(sensors({"seed": 5, "accel_fault": fault, "accel_fault_at": at}, n), a, x)
    assert np.array_equal(out[IMU][:onset], healthy[IMU][:onset])
    assert np.array_equal(out[TRAVEL], healthy[TRAVEL])
    after = out[IMU][onset:]
    if fault == "stuck":
        assert np.all(after == healthy[IMU][onset - 1])
    elif fault == "saturated":
        assert np.all(after == 2**19 * ADXL355_LSB)
    else:
        assert np.all(after == 0.0) and not np.any(out[IMU][:onset] == 0.0)
    assert np.all(np.isfinite(out[TRAVEL]))


def test_fault_at_t0_and_no_fault_by_default():
    """A fault from t0 shows in the reset's outputs too; "none" ignores accel_fault_at."""
    assert SensorSuite().reset({"accel_fault": "dropout"})[IMU][0] == 0.0
    assert SensorSuite().reset({"accel_fault": "saturated"})[IMU][0] == 2**19 * ADXL355_LSB
    stuck = SensorSuite()
    first = stuck.reset({"accel_fault": "stuck"})[IMU]
    moving = run(stuck, np.full((20, 1), 3.0), np.zeros((20, 1)))
    assert np.all(moving[IMU] == first[0])
    none = run(sensors({"accel_fault_at": 0.0, "seed": 1}), np.full((20, 1), 3.0), np.zeros((20, 1)))
    assert np.all(np.isfinite(none[IMU])) and len(set(none[IMU][:, 0])) > 10


# --- numpy == kernels, reproducibility, engine ----------------------------------------------------------------------

BATCH = {"accel_noise_density": np.array([2e-3, 5e-4, 1e-2]), "accel_drift": np.array([1e-3, 0.0, 5e-3]),
         "accel_offset": np.array([0.1, -0.2, 0.0]), "accel_bandwidth_hz": np.array([250.0, 30.0, 1e6]),
         "accel_range": np.array([20.0, 12.0, 30.0]), "accel_resolution": np.array([ADXL355_LSB, 1e-3, 0.0]),
         "accel_fault_at": np.array([0.3, 0.7, 5.0]), "travel_noise_density": np.array([1e-6, 3e-5, 0.0]),
         "travel_drift": np.array([1e-5, 0.0, 2e-5]), "travel_offset": np.array([5e-4, 0.0, -1e-3]),
         "travel_bandwidth_hz": np.array([200.0, 499.0, 100.0]), "travel_range": np.array([0.1, 0.05, 0.2]),
         "travel_resolution": np.array([0.2 / 4096, 0.0, 1e-4]), "seed": np.array([1, 2, 3])}


def excitation(steps, n=3):
    t = np.arange(steps) * H
    a = np.stack([3 * np.sin(2 * np.pi * 5 * t), 15 * np.sin(2 * np.pi * 12 * t), np.cos(2 * np.pi * 2 * t)], axis=1)
    x = np.stack([0.06 * np.sin(2 * np.pi * 3 * t), 0.07 * np.sin(2 * np.pi * 1 * t), 0.01 * t], axis=1)
    return a[:, :n], x[:, :n]


@needs_numba
@pytest.mark.parametrize("fault", ["none", "stuck", "saturated", "dropout"])
def test_numpy_equals_kernels(fault):
    """A batch of three different sensors (noise, drift, filters, quantisation, saturation, a fault): the numpy
    output/step and the compiled kernels give the same readings bit for bit; after a compiled run the numpy path
    continues on the same state (and the other way round)."""
    params = {**BATCH, "accel_fault": fault}
    a, x = excitation(1200)
    ref = run_numpy(sensors(params), a, x)
    fast = run_kernel(sensors(params), a, x)
    mixed_block = sensors(params)
    first = run_kernel(mixed_block, a[:500], x[:500])
    second = run_numpy(mixed_block, a[500:900], x[500:900])
    third = run_kernel(mixed_block, a[900:], x[900:])
    for t in (IMU, TRAVEL):
        assert np.array_equal(fast[t], ref[t], equal_nan=True), t
        assert np.array_equal(np.concatenate([first[t], second[t], third[t]]), ref[t], equal_nan=True), t
    assert np.any(ref[IMU][:, 1] == 12.0)  # the second sensor saturates
    assert len(np.unique(ref[IMU][:250, 0])) > 200  # and the first is noisy


def test_reset_reproduces_the_record():
    """Same seed: the same record (also after a reset of a used block); another seed: another record."""
    a, x = excitation(300)
    block = sensors(BATCH)
    first = run(block, a, x)
    block.reset(BATCH)
    again = run(block, a, x)
    other = run(sensors({**BATCH, "seed": np.array([7, 8, 9])}), a, x)
    for t in (IMU, TRAVEL):
        assert np.array_equal(first[t], again[t])
    assert np.all(np.any(first[IMU] != other[IMU], axis=0))
    assert np.all(np.any(first[TRAVEL][:, :2] != other[TRAVEL][:, :2], axis=0))  # (the third has no travel noise)
    # a batch element's noise depends on its seed and index, not on the batch size
    single = run(sensors({k: v[0] for k, v in BATCH.items()}), a[:, :1], x[:, :1])
    assert np.array_equal(single[IMU][:, 0], first[IMU][:, 0])


TRUTH_A = 2.0 * np.sin(2 * np.pi * 4.0 * np.arange(1000) * H)  # a table: no transcendental in the kernel
TRUTH_X = 0.03 * np.sin(2 * np.pi * 1.5 * np.arange(1000) * H)


class Pacer(Block):
    """A known body acceleration and travel: a_k = 2 sin(2 pi 4 t_k) m/s^2, x_k = 0.03 sin(2 pi 1.5 t_k) m."""

    NAME = "pacer"
    OUTPUTS = ("plant/body_acceleration", "plant/suspension_travel")

    def _reset(self, params, n):
        self.k = np.zeros(1, dtype=np.int64)
        return self._at(0)

    def _at(self, k):
        return {"plant/body_acceleration": np.full(self.n, TRUTH_A[k]),
                "plant/suspension_travel": np.full(self.n, TRUTH_X[k])}

    def step(self, inputs, h):
        self.k[0] += 1
        return self._at(self.k[0])

    def kernel(self, h):
        return kernels.Kernel(_pacer_kernel, (self.k, TRUTH_A, TRUTH_X))


@kernels.kernel
def _pacer_kernel(state, inputs, outputs, h):
    """:meth:`Pacer.step` (compiled by numba)."""
    counter, table_a, table_x = state
    counter[0] += 1
    acc, travel = outputs
    for i in range(acc.size):
        acc[i] = table_a[counter[0]]
        travel[i] = table_x[counter[0]]


@needs_numba
def test_engine_compiled_equals_numpy():
    """In a graph (a pacer publishing the truth, the sensors reading it): the engine's compiled loop and its numpy
    loop record the same readings bit for bit, and both are what the block alone gives."""
    graph = Graph({"plant": Node(Pacer, {}, "pacer"), "sensors": Node(SensorSuite, {"seed": 3})}, h=H, steps=400)
    batch = {"sensors": {"accel_noise_density": np.array([1e-3, 2e-3]), "accel_fault_at": np.array([0.1, 0.2]),
                         "accel_fault": "stuck"}}
    keep = [IMU, TRAVEL, "plant/body_acceleration"]
    fast = engine.simulate(graph, batch=batch, keep=keep)
    ref = engine.simulate(graph, batch=batch, keep=keep, backend="numpy")
    assert (fast.backend, ref.backend) == ("compiled", "numpy")
    for t in keep:
        assert np.array_equal(fast.series[t], ref.series[t]), t
    truth_a, truth_x = TRUTH_A[:401], TRUTH_X[:401]
    block = sensors({"seed": 3, "accel_noise_density": np.array([1e-3, 2e-3]), "accel_fault_at": np.array([0.1, 0.2]),
                     "accel_fault": "stuck"})
    alone = run_numpy(block, np.stack([truth_a] * 2, axis=1), np.stack([truth_x] * 2, axis=1))
    for t in (IMU, TRAVEL):  # feedthrough: reading k from the truth of step k
        assert np.array_equal(ref.series[t], alone[t]), t
    assert np.all(ref.series[IMU][100:, 0] == ref.series[IMU][99, 0])


# --- parameters -----------------------------------------------------------------------------------------------------

@pytest.mark.parametrize(("params", "match"), [
    ({"accel_noise_density": -1e-4}, r"'accel_noise_density' = -0.0001 is invalid; allowed: a finite float in \[0.0"),
    ({"accel_fault": "frozen"}, "'accel_fault' = 'frozen' is invalid; allowed: one of none, stuck, saturated, dropout"),
    ({"travel_bandwidth_hz": 0.0}, r"'travel_bandwidth_hz' = 0.0 is invalid; allowed: a finite float in \[0.001"),
    ({"accel_fault_at": -1.0}, "'accel_fault_at' = -1.0 is invalid"),
    ({"seed": 1.5}, "'seed' = 1.5 is invalid; allowed: a finite int"),
    ({"travel_resolution": 0.2, "travel_range": 0.1}, "'travel_resolution' = 0.2 is invalid; allowed: at most "
                                                      "travel_range"),
    ({"accel_nosie_density": 1e-4}, "did you mean 'accel_noise_density'"),
])
def test_bad_parameters_are_refused(params, match):
    with pytest.raises(ParameterError, match=match):
        SensorSuite().reset(params)


def test_declarations():
    """Every parameter has a description, and a unit and range where numeric; the defaults are the documented ones
    in SI; both outputs are feedthrough, each depending on its own input only."""
    for spec in SensorSuite.PARAMS:
        assert spec.description
        if spec.kind == "float":
            assert spec.unit and spec.lo is not None and spec.hi is not None and spec.lo <= spec.default <= spec.hi
    d = {s.name: s.default for s in SensorSuite.PARAMS}
    assert d["accel_noise_density"] == pytest.approx(25e-6 * 9.80665)
    assert d["accel_resolution"] == pytest.approx(3.9e-6 * 9.80665, rel=2e-3)
    assert d["accel_range"] == pytest.approx(2.048 * 9.80665) and d["accel_bandwidth_hz"] == 250.0
    assert d["accel_offset"] == pytest.approx(0.025 * 9.80665)
    assert d["travel_range"] == 0.1 and d["travel_resolution"] == 0.2 / 4096 and d["travel_bandwidth_hz"] == 200.0
    assert SensorSuite.feedthrough_outputs({}) == SensorSuite.OUTPUTS
    assert SensorSuite.depends_on(IMU) == ("plant/body_acceleration",)
    assert SensorSuite.depends_on(TRAVEL) == ("plant/suspension_travel",)
    assert sensors().output({"plant/body_acceleration": np.zeros(1), "plant/suspension_travel": np.zeros(1)}, H)[IMU] \
        .shape == (1,)
