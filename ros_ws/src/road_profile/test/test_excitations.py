"""Tests of the laboratory test excitations: filtered white noise (Secs. 5.5.1, 6.3), sine, bump, CSV."""

import numpy as np
import pytest
from scipy.signal import csd, freqz, lfilter, sosfilt, welch

from mr_core.block import ParameterError
from road_profile.excitations import (
    EXCITATIONS,
    FIR_CUTOFF_GAIN_DB,
    SHAPES,
    Bump,
    CsvReplay,
    FilteredNoise,
    Sine,
    butter_lowpass,
    filtered_noise,
    firls_lowpass,
)
from road_profile.psd_road import band_mask

DT = 1e-3
N = 120_000  # the default 120 s record at 1 kHz
BAND = (0.5, 100.0)
V_RMS = 0.1
NPERSEG = 2000  # Welch: 2 s Hann segments, 0.5 Hz bins (the cut-offs fall on bins)


def noise(shape, seed=0, dt=DT, n=N):
    return filtered_noise(shape, V_RMS, dt, n, BAND, seed)


def white_level(dt=DT, n=N):
    """Flat one-sided velocity PSD G_v0 = v_rms^2 / (n_lines df) [m^2 s^-2 / Hz]."""
    return V_RMS**2 / (np.count_nonzero(band_mask(np.fft.rfftfreq(n, dt), BAND, dt)) / (n * dt))


def gain_db(shape):
    """Welch estimate of the shape's velocity PSD over that of white100 (same seed) [dB]."""
    f, p_white = welch(noise("white100")[1], fs=1 / DT, nperseg=NPERSEG)
    _, p_shape = welch(noise(shape)[1], fs=1 / DT, nperseg=NPERSEG)
    return f, 10 * np.log10(p_shape / p_white)


def at(f, values, freq):
    return values[np.argmin(np.abs(f - freq))]


def run(block, params, steps, batch=None):
    """Outputs at t0 .. t0 + steps dt, as (displacement, velocity) arrays of shape (steps + 1, batch)."""
    out = [block.reset(params, batch)]
    out += [block.step({}, params.get("dt", DT)) for _ in range(steps)]
    return tuple(np.array([o[topic] for o in out]) for topic in ("road/displacement", "road/velocity"))


def test_white100_velocity_psd_flat_and_rms():
    displacement, velocity = noise("white100")
    f, p = welch(velocity, fs=1 / DT, nperseg=NPERSEG)
    in_band = (f >= 1.0) & (f <= 90.0)
    deviation = 10 * np.log10(p[in_band] / white_level())
    rms = np.sqrt(np.mean(velocity**2))
    print(f"\nwhite100: G_v0 = {white_level():.3e} m^2/s^2/Hz, Welch 1-90 Hz within {deviation.min():+.2f}"
          f" / {deviation.max():+.2f} dB, v_rms = {rms:.5f} m/s, x_rms = {1e3 * displacement.std():.2f} mm")
    assert np.abs(deviation).max() < 1.0
    assert rms == pytest.approx(V_RMS, rel=0.02)


@pytest.mark.parametrize("shape", ["lp25", "lp10"])
def test_least_squares_fir_gains(shape):
    cutoff = SHAPES[shape][1]
    taps = firls_lowpass(cutoff, DT)
    _, design = freqz(taps, worN=[cutoff], fs=1 / DT)
    f, gain = gain_db(shape)
    below, edge, octave = (at(f, gain, x * cutoff) for x in (0.5, 1.0, 2.0))
    print(f"\n{shape}: {taps.size} taps, design |H(f_c)|^2 = {20 * np.log10(abs(design[0])):.2f} dB;"
          f" Welch gain {below:+.2f} dB at f_c/2, {edge:+.2f} dB at f_c, {octave:+.1f} dB at 2 f_c")
    assert 20 * np.log10(abs(design[0])) == pytest.approx(FIR_CUTOFF_GAIN_DB, abs=0.5)
    assert abs(below) < 1.0
    assert edge == pytest.approx(FIR_CUTOFF_GAIN_DB, abs=1.0)
    assert octave < -20.0


def test_butter25_gain_roll_off_and_causal_phase():
    f, gain = gain_db("butter25")
    roll_band = (f >= 50.0) & (f <= 90.0)
    slope = np.polyfit(np.log2(f[roll_band]), gain[roll_band], 1)[0]
    x_white, x_butter = noise("white100")[0], noise("butter25")[0]
    fc, cross = csd(x_white, x_butter, fs=1 / DT, nperseg=NPERSEG)
    phase = np.degrees(np.angle(at(fc, cross, 25.0)))
    octave = at(f, gain, 90.0) - at(f, gain, 45.0)
    print(f"\nbutter25: gain {at(f, gain, 25.0):+.2f} dB at 25 Hz, roll-off {slope:+.2f} dB/octave over 50-90 Hz,"
          f" {octave:+.2f} dB from 45 to 90 Hz, phase {phase:+.1f} deg at 25 Hz")
    assert at(f, gain, 25.0) == pytest.approx(-3.01, abs=0.5)
    assert slope == pytest.approx(-12.0, abs=1.0)
    assert phase == pytest.approx(-90.0, abs=2.0)  # causal 2nd-order low-pass, not zero-phase filtfilt


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_seed_reproducible_and_distinct(shape):
    x0, v0 = noise(shape, seed=3, n=10_000)
    x1, v1 = noise(shape, seed=3, n=10_000)
    x2, _ = noise(shape, seed=4, n=10_000)
    np.testing.assert_array_equal(x0, x1)
    np.testing.assert_array_equal(v0, v1)
    assert not np.allclose(x0, x2)


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_periodic_record_wraps_smoothly(shape):
    displacement, velocity = noise(shape)
    for record in (displacement, velocity):
        assert abs(record[0] - record[-1]) <= np.abs(np.diff(record)).max()


def run_causal_filter(shape, x):
    """The shape's filter run causally (from rest) over ``x`` in the time domain."""
    kind, cutoff = SHAPES[shape]
    if kind == "fir":
        return lfilter(firls_lowpass(cutoff, DT), 1.0, x)
    return sosfilt(butter_lowpass(cutoff, DT), x)


@pytest.mark.parametrize("shape", ["lp10", "lp25", "butter25"])
def test_shapes_filter_the_same_white_signal(shape):
    """Each filtered shape equals its causal filter run over white100 (same seed), in periodic steady state."""
    for got, white in zip(noise(shape), noise("white100")):
        steady = run_causal_filter(shape, np.tile(white, 2))[N:]
        np.testing.assert_allclose(got, steady, rtol=0, atol=1e-12 * np.abs(white).max())


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_velocity_is_derivative(shape):
    dt = 5e-4
    displacement, velocity = noise(shape, dt=dt, n=20_000)
    finite = np.gradient(displacement, dt)
    err = np.abs(finite[1:-1] - velocity[1:-1]).max() / np.abs(velocity).max()
    # central-difference error (2 pi f dt)^2 / 6 of the velocity: 1.6 % at 100 Hz
    assert err < (2 * np.pi * BAND[1] * dt) ** 2 / 6


def test_default_level_gives_isolator_stroke():
    """RMS working space of the Sec. 5.5.1 isolator (M = 115 kg, K = 113.5 kN/m, zeta = 0.1), off state."""
    omega_n, zeta = np.sqrt(113.5e3 / 115.0), 0.1
    omega = 2 * np.pi * np.fft.rfftfreq(N, DT)
    receptance = 1j * omega / (omega_n**2 - omega**2 + 2j * zeta * omega_n * omega)
    expected = np.sqrt(white_level() / (8 * zeta * omega_n))
    strokes = {}
    for shape in sorted(SHAPES):
        z = np.fft.irfft(np.fft.rfft(noise(shape)[1]) * receptance, N)
        strokes[shape] = z.std()
    print("\nisolator RMS working space: " + ", ".join(f"{s} {1e3 * v:.2f} mm" for s, v in strokes.items())
          + f"; sqrt(G_v0 / (8 zeta omega_n)) = {1e3 * expected:.2f} mm")
    assert strokes["white100"] == pytest.approx(expected, rel=0.05)
    assert all(1e-3 < v < 5e-3 for v in strokes.values())


def test_block_replays_record_and_wraps():
    params = {"shape": "lp25", "record_length_s": 10.0, "seed": 7}
    z, zd = run(FilteredNoise(), params, 12_000, batch=3)
    displacement, velocity = filtered_noise("lp25", V_RMS, DT, 10_000, BAND, 7)
    assert z.shape == (12_001, 3) and z.dtype == np.float64
    np.testing.assert_array_equal(z, np.repeat(np.concatenate([displacement, displacement[:2001]])[:, None], 3, 1))
    np.testing.assert_array_equal(zd[:, 0], np.concatenate([velocity, velocity[:2001]]))


def test_sine_values_and_derivative():
    params = {"amplitude_m": [0.01, 0.002], "freq_hz": [3.0, 40.0], "phase": 0.3}
    z, zd = run(Sine(), params, 2000)
    t = np.arange(2001)[:, None] * DT
    omega = 2 * np.pi * np.array([3.0, 40.0])
    amplitude = np.array([0.01, 0.002])
    np.testing.assert_allclose(z, amplitude * np.sin(omega * t + 0.3), rtol=0, atol=1e-15)
    np.testing.assert_allclose(zd, amplitude * omega * np.cos(omega * t + 0.3), rtol=0, atol=1e-13)
    finite = np.gradient(z, DT, axis=0)[1:-1]
    assert np.abs(finite - zd[1:-1]).max() < (omega * DT).max() ** 2 / 6 * np.abs(zd).max()


def test_bump_values_and_derivative():
    height, duration, start = 0.05, 0.2, 0.1
    z, zd = run(Bump(), {"height_m": height, "duration_s": duration, "start_s": start}, 500)
    z, zd = z[:, 0], zd[:, 0]
    k_start, k_peak, k_end = (round(x / DT) for x in (start, start + duration / 2, start + duration))
    assert np.all(z[:k_start + 1] == 0.0) and np.all(z[k_end:] == pytest.approx(0.0, abs=1e-15))
    assert np.all(zd[:k_start + 1] == 0.0) and np.all(zd[k_end + 1:] == 0.0)
    assert z[k_peak] == pytest.approx(height, rel=1e-12)
    assert z.max() == z[k_peak] and zd.max() == pytest.approx(np.pi * height / duration, rel=1e-3)
    tau = np.arange(k_start, k_end + 1) * DT - start
    np.testing.assert_allclose(zd[k_start:k_end + 1], np.pi * height / duration * np.sin(2 * np.pi * tau / duration),
                               rtol=0, atol=1e-12)
    finite = np.gradient(z, DT)[1:-1]
    # the acceleration jumps by 2 pi^2 H / D^2 at both ends: a central difference there is off by
    # half of it times dt, i.e. pi dt / D of the peak velocity (elsewhere (2 pi dt / D)^2 / 6)
    assert np.abs(finite - zd[1:-1]).max() < np.pi * DT / duration * np.abs(zd).max()


def test_bump_batch_pothole():
    z, _ = run(Bump(), {"height_m": [0.02, -0.03], "duration_s": 0.1, "start_s": [0.0, 0.2]}, 400)
    assert z[50, 0] == pytest.approx(0.02) and z[:200, 1].max() == 0.0 and z[250, 1] == pytest.approx(-0.03)


def write_csv(path, header, rows):
    path.write_text(",".join(header) + "\n" + "".join(",".join(str(v) for v in row) + "\n" for row in rows))
    return str(path)


def test_csv_round_trip_on_grid(tmp_path):
    t = 2.0 + np.arange(50) * DT  # the file's clock starts at 2 s: replayed from the run's t0
    x, v = 1e-3 * np.sin(t), 1e-3 * np.cos(t)
    path = write_csv(tmp_path / "road.csv", ["t", "displacement", "velocity"], zip(t, x, v))
    z, zd = run(CsvReplay(), {"path": path}, 60, batch=2)
    np.testing.assert_array_equal(z[:50, 1], x)
    np.testing.assert_array_equal(zd[:50, 0], v)
    assert np.all(z[50:] == x[-1]) and np.all(zd[50:] == 0.0)  # end of file: hold, zero velocity


def test_csv_interpolates_and_differentiates(tmp_path):
    t = np.array([0.0, 0.01, 0.02, 0.035])  # coarser than dt and not uniform
    x = np.array([0.0, 1e-3, 0.0, 3e-3])
    path = write_csv(tmp_path / "coarse.csv", [" t", "z "], zip(t, x))
    z, zd = run(CsvReplay(), {"path": path, "column": "z"}, 50)
    grid = np.arange(36) * DT
    np.testing.assert_allclose(z[:36, 0], np.interp(grid, t, x), rtol=0, atol=1e-15)
    np.testing.assert_allclose(zd[1:9, 0], 0.1)  # central difference: the segment slope 1e-3 m / 10 ms
    np.testing.assert_allclose(zd[21:35, 0], 0.2)
    assert zd[10, 0] == pytest.approx(0.0, abs=1e-12)  # the corner at 10 ms: mean of +0.1 and -0.1
    assert np.all(z[36:, 0] == 3e-3) and np.all(zd[36:, 0] == 0.0)


def test_csv_velocity_column_optional(tmp_path):
    t = np.arange(20) * DT
    path = write_csv(tmp_path / "v.csv", ["t", "displacement", "velocity"], zip(t, t**2, 0 * t + 7.0))
    _, zd_file = run(CsvReplay(), {"path": path}, 19)
    _, zd_diff = run(CsvReplay(), {"path": path, "velocity_column": ""}, 19)
    assert np.all(zd_file == 7.0)
    np.testing.assert_allclose(zd_diff[1:-1, 0], 2 * t[1:-1])


@pytest.mark.parametrize(
    ("content", "params", "match"),
    [
        (None, {}, "not found"),
        ("t,displacement\n0,0\n0.001,1\n", {"column": "z"}, "no column 'z'.*allowed: one of t, displacement"),
        ("time,displacement\n0,0\n0.001,1\n", {}, "no column 't'"),
        ("t,displacement\n0,0\n0.001,nan\n0.002,0\n", {}, "non-finite value at line 3"),
        ("t,displacement\n0,0\n0.002,1\n0.001,0\n", {}, "does not increase at line 4"),
        ("t,displacement\n0,0\n0.001,abc\n", {}, "line 3"),
        ("t,displacement\n0,0\n0.001\n", {}, "line 3: 1 fields"),
        ("t,displacement\n0,0\n", {}, "at least two data rows"),
        ("t,displacement\n0,0\n0.0004,1\n", {}, "spans"),
    ],
)
def test_csv_errors_name_the_file(tmp_path, content, params, match):
    path = tmp_path / "bad.csv"
    if content is not None:
        path.write_text(content)
    with pytest.raises(ParameterError, match=match) as info:
        CsvReplay().reset({"path": str(path), **params})
    assert "bad.csv" in str(info.value)


@pytest.mark.parametrize(
    ("block", "params"),
    [
        (FilteredNoise, {"record_length_s": 10.0}),
        (Sine, {}),
        (Bump, {}),
    ],
)
def test_step_mismatch_raises(block, params):
    b = block()
    b.reset(params)
    b.step({}, DT * (1 + 1e-14))
    with pytest.raises(ValueError, match="dt"):
        b.step({}, 2 * DT)


def test_csv_step_mismatch_raises(tmp_path):
    path = write_csv(tmp_path / "ok.csv", ["t", "displacement"], [(0.0, 0.0), (DT, 1.0)])
    b = CsvReplay()
    b.reset({"path": path})
    with pytest.raises(ValueError, match="dt"):
        b.step({}, 2 * DT)


@pytest.mark.parametrize(
    ("block", "params"),
    [
        (FilteredNoise, {"shape": "pink"}),
        (FilteredNoise, {"velocity_rms": -0.1}),
        (FilteredNoise, {"band_lo_hz": 0.0}),
        (FilteredNoise, {"band_lo_hz": 0.005}),
        (FilteredNoise, {"band_hi_hz": 600.0}),
        (FilteredNoise, {"shape": "lp25", "band_hi_hz": 20.0}),
        (FilteredNoise, {"shape": "lp10", "band_lo_hz": 12.0}),
        (FilteredNoise, {"seed": 1.5}),
        (FilteredNoise, {"dt": 1e-5}),
        (FilteredNoise, {"record_length_s": float("inf")}),
        (Sine, {"freq_hz": 500.0}),
        (Sine, {"amplitude_m": -1.0}),
        (Sine, {"phase": float("nan")}),
        (Sine, {"frequency": 5.0}),
        (Bump, {"duration_s": 1e-3}),
        (Bump, {"height_m": 2.0}),
        (Bump, {"start_s": -1.0}),
        (CsvReplay, {"path": 3}),
        (CsvReplay, {"dt": 0.0}),
    ],
)
def test_bad_parameters_raise(block, params):
    with pytest.raises(ParameterError):
        block().reset(params)


@pytest.mark.parametrize("block", [FilteredNoise, Sine, Bump])
def test_outputs_are_read_only(block):
    out = block().reset({"record_length_s": 10.0} if block is FilteredNoise else {})
    with pytest.raises(ValueError):
        out["road/displacement"][0] = 1.0


def test_excitation_names():
    assert {name: cls.NAME for name, cls in EXCITATIONS.items()} == {name: name for name in EXCITATIONS}
    assert all(cls.OUTPUTS == ("road/displacement", "road/velocity") and cls.INPUTS == ()
               for cls in EXCITATIONS.values())
