"""Tests of the Eq. 5-14 road generator, its PSD fit and the clock-driven road block."""

import numpy as np
import pytest

from mr_core.block import ParameterError
from road_profile.psd_road import (
    DEFAULT_BAND_HZ,
    MPH,
    ROAD_CLASSES,
    PsdRoad,
    fit_psd,
    generate_profile,
    temporal_psd,
)
from road_profile.psd_road_plots import plot_profile

DT = 1e-3
N = 200_000  # 200 s at 1 kHz


def road(name, seed=0, n=N):
    C, w, mph = ROAD_CLASSES[name]
    return generate_profile(C, w, mph * MPH, DT, n, DEFAULT_BAND_HZ, seed)


@pytest.mark.parametrize("name", sorted(ROAD_CLASSES))
def test_fit_recovers_table_5_3(name):
    C, w, mph = ROAD_CLASSES[name]
    displacement, _ = road(name)
    C_fit, w_fit = fit_psd(displacement, DT, mph * MPH, DEFAULT_BAND_HZ)
    print(f"\n{name}: C_fit = {C_fit:.3e} (target {C:.1e}, {C_fit / C - 1:+.1%}), w_fit = {w_fit:.3f} (target {w})")
    assert C_fit == pytest.approx(C, rel=0.2)
    assert w_fit == pytest.approx(w, abs=0.1)


def test_seed_reproducible_and_distinct():
    x0, v0 = road("motorway", seed=3)
    x1, v1 = road("motorway", seed=3)
    x2, _ = road("motorway", seed=4)
    np.testing.assert_array_equal(x0, x1)
    np.testing.assert_array_equal(v0, v1)
    assert not np.allclose(x0, x2)


def test_velocity_is_derivative():
    displacement, velocity = road("minor")
    finite = np.gradient(displacement, DT)
    # central-difference error ~ (2 pi f dt)^2 / 6 of the velocity, < 1.5 % at 15 Hz
    err = np.abs(finite[1:-1] - velocity[1:-1]).max() / np.abs(velocity).max()
    assert err < 2e-3


def test_periodic_record_wraps_smoothly():
    displacement, velocity = road("motorway")
    # the sample after the last one is sample 0: the wrap-around step looks like any other
    jump = abs(displacement[0] - displacement[-1])
    assert jump <= np.abs(np.diff(displacement)).max()
    assert abs(velocity[0] - velocity[-1]) <= np.abs(np.diff(velocity)).max()


def test_no_content_outside_band():
    displacement, velocity = road("principal")
    f = np.fft.rfftfreq(N, DT)
    for signal in (displacement, velocity):
        power = np.abs(np.fft.rfft(signal)) ** 2
        outside = (f < DEFAULT_BAND_HZ[0] * (1 - 1e-9)) | (f > DEFAULT_BAND_HZ[1] * (1 + 1e-9))
        assert power[outside].max() < 1e-20 * power.max()


@pytest.mark.parametrize("name", sorted(ROAD_CLASSES))
def test_variance_matches_band_integral(name):
    C, w, mph = ROAD_CLASSES[name]
    V = mph * MPH
    displacement, _ = road(name)
    f = np.fft.rfftfreq(N, DT)
    df = f[1]
    in_band = (f >= DEFAULT_BAND_HZ[0] - 1e-9) & (f <= DEFAULT_BAND_HZ[1] + 1e-9)
    bin_sum = temporal_psd(f[in_band], C, w, V).sum() * df
    f_lo, f_hi = DEFAULT_BAND_HZ
    integral = C * V ** (w - 1) * (f_lo ** (1 - w) - f_hi ** (1 - w)) / (w - 1)
    variance = displacement.var()
    print(f"\n{name}: rms = {1e3 * np.sqrt(variance):.2f} mm, variance / integral of G = {variance / integral:.4f}")
    assert variance == pytest.approx(bin_sum, rel=1e-9)
    assert variance == pytest.approx(integral, rel=0.05)


def test_block_replays_record_and_wraps():
    block = PsdRoad()
    params = {"profile": "minor", "record_length_s": 10.0, "seed": 7}
    out = block.reset(params, batch=3)
    C, w, mph = ROAD_CLASSES["minor"]
    displacement, velocity = generate_profile(C, w, mph * MPH, DT, 10_000, DEFAULT_BAND_HZ, 7)
    got = [out]
    got += [block.step({}, DT) for _ in range(12_000)]
    z = np.array([o["road/displacement"] for o in got])
    zd = np.array([o["road/velocity"] for o in got])
    assert z.shape == (12_001, 3) and z.dtype == np.float64
    expected = np.concatenate([displacement, displacement[:2001]])
    np.testing.assert_array_equal(z, np.repeat(expected[:, None], 3, axis=1))
    np.testing.assert_array_equal(zd[:, 0], np.concatenate([velocity, velocity[:2001]]))


def test_block_overrides_and_custom():
    block = PsdRoad()
    base = block.reset({"profile": "principal", "record_length_s": 10.0})["road/displacement"][0]
    same = block.reset({"profile": "custom", "C": 50e-8, "w": 2.5, "speed_mph": 60.0, "record_length_s": 10.0})
    assert same["road/displacement"][0] == base
    faster = block.reset({"profile": "principal", "speed_mph": 80.0, "record_length_s": 10.0})
    assert faster["road/displacement"][0] != base


@pytest.mark.parametrize(
    "params",
    [
        {"profile": "gravel"},
        {"profile": "custom"},
        {"profile": "custom", "C": 1e-7, "w": 2.5},
        {"C": -1e-7},
        {"w": float("nan")},
        {"band_lo_hz": 0.0},
        {"band_lo_hz": 20.0},
        {"band_hi_hz": 600.0},
        {"band_lo_hz": 0.005, "record_length_s": 120.0},
        {"seed": 1.5},
        {"seed": [1, 2]},
        {"dt": 0.0},
        {"speedmph": 60.0},
    ],
)
def test_bad_parameters_raise(params):
    with pytest.raises(ParameterError):
        PsdRoad().reset(params)


def test_unknown_profile_names_choices():
    with pytest.raises(ParameterError, match="motorway, principal, minor, custom"):
        PsdRoad().reset({"profile": "gravel"})


def test_step_mismatch_raises():
    block = PsdRoad()
    block.reset({"record_length_s": 10.0})
    block.step({}, 1e-3 * (1 + 1e-14))
    with pytest.raises(ValueError, match="dt"):
        block.step({}, 2e-3)


def test_outputs_are_read_only():
    out = PsdRoad().reset({"record_length_s": 10.0})
    with pytest.raises(ValueError):
        out["road/displacement"][0] = 1.0


def test_plot_profile_writes_png(tmp_path):
    C, w, mph = ROAD_CLASSES["motorway"]
    displacement, _ = road("motorway")
    path = tmp_path / "fig_5_12.png"
    plot_profile(np.arange(N) * DT, displacement, DT, mph * MPH, C, w, DEFAULT_BAND_HZ, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
