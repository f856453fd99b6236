"""Tests of the actuator frequency-response identification (thesis Sec. 6.3.1, Fig. 6-5)."""

import json
import math

import numpy as np
import pytest
from scipy import signal

from hils_bridge.identification import (
    FrequencyResponse,
    analytic_response,
    broadband_demand,
    effective_delay_s,
    frequency_response,
    model_frequency_response,
    natural_frequency_rad_s,
)
from hils_bridge.identification_plots import plot_frequency_response

H = 1e-3  # exchange step, s
BANDWIDTH_HZ = 40.0
ZETA = 0.707
DELAY_SAMPLES = 3
POINT_KEYS = {"f_hz", "magnitude", "magnitude_db", "phase_deg", "delay_ms", "coherence"}


def _delayed(x: np.ndarray, n: int) -> np.ndarray:
    """``x`` delayed by ``n`` whole samples (zeros shifted in)."""
    return np.concatenate([np.zeros(n), x[:-n]]) if n else x.copy()


def _rig(x: np.ndarray) -> np.ndarray:
    """Known rig: ZOH-discretised 2nd-order low-pass (40 Hz, z = 0.707) followed by a 3-sample pure delay."""
    wn = natural_frequency_rad_s(BANDWIDTH_HZ, ZETA)
    num, den, _ = signal.cont2discrete(([wn * wn], [1.0, 2.0 * ZETA * wn, wn * wn]), H, method="zoh")
    return _delayed(signal.lfilter(np.ravel(num), den, x), DELAY_SAMPLES)


@pytest.fixture(scope="module")
def demand() -> np.ndarray:
    return broadband_demand(60.0, H)


@pytest.fixture(scope="module")
def rig_response(demand) -> np.ndarray:
    return _rig(demand)


@pytest.fixture(scope="module")
def rig_fr(demand, rig_response) -> FrequencyResponse:
    return frequency_response(demand, rig_response, H)


# ----------------------------------------------------------------------------------------------------------------------
# Model
# ----------------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("zeta", [0.5, 0.707, 0.9])
def test_analytic_response_is_minus_3db_at_bandwidth(zeta):
    mag = abs(analytic_response(BANDWIDTH_HZ, BANDWIDTH_HZ, zeta, 0.0))
    assert mag == pytest.approx(1.0 / math.sqrt(2.0), rel=1e-12)
    # transport delay changes only the phase
    H_d = analytic_response(BANDWIDTH_HZ, BANDWIDTH_HZ, zeta, 6e-3)
    assert abs(H_d) == pytest.approx(mag, rel=1e-12)
    assert abs(analytic_response(1e-6, BANDWIDTH_HZ, zeta, 0.0)) == pytest.approx(1.0, abs=1e-9)


def test_analytic_low_frequency_group_delay_matches_effective_delay():
    f = np.array([0.01, 0.02])
    for h in (None, H):
        Hf = analytic_response(f, BANDWIDTH_HZ, ZETA, 3e-3, h)
        group = -np.diff(np.unwrap(np.angle(Hf)))[0] / (2.0 * np.pi * np.diff(f)[0])
        assert group == pytest.approx(effective_delay_s(BANDWIDTH_HZ, ZETA, 3e-3, h), rel=1e-6)
    # for z = 1/sqrt(2) w_n equals the -3 dB frequency
    assert natural_frequency_rad_s(BANDWIDTH_HZ, 1.0 / math.sqrt(2.0)) == pytest.approx(2 * math.pi * BANDWIDTH_HZ)


# ----------------------------------------------------------------------------------------------------------------------
# Excitation
# ----------------------------------------------------------------------------------------------------------------------
def test_broadband_demand_rms_ends_spectrum_and_seed(demand):
    assert demand.shape == (60000,)
    assert float(np.sqrt(np.mean(demand**2))) == pytest.approx(1e-3, rel=0.01)
    assert demand[0] == 0.0 and demand[-1] == 0.0
    assert np.max(np.abs(demand[:5])) < 1e-5 and np.max(np.abs(demand[-5:])) < 1e-5  # smooth fade: < 1 % of RMS

    f, pxx = signal.welch(demand, fs=1.0 / H, nperseg=2048)

    def level_db(f0):  # mean PSD over +-2 Hz
        return 10.0 * np.log10(np.mean(pxx[np.abs(f - f0) <= 2.0]))

    assert level_db(5.0) - level_db(100.0) > 10.0  # 2 x cutoff

    np.testing.assert_array_equal(broadband_demand(60.0, H), demand)
    assert not np.array_equal(broadband_demand(60.0, H, seed=1), demand)
    short = broadband_demand(2.0, 2e-3, rms=5e-3, seed=3)
    assert short.shape == (1000,)
    assert float(np.sqrt(np.mean(short**2))) == pytest.approx(5e-3, rel=0.01)


def test_broadband_demand_rejects_cutoff_above_nyquist():
    with pytest.raises(ValueError, match="Nyquist"):
        broadband_demand(1.0, 1e-2, cutoff_hz=60.0)


# ----------------------------------------------------------------------------------------------------------------------
# Identification
# ----------------------------------------------------------------------------------------------------------------------
def test_known_rig_delay_and_bandwidth(rig_fr):
    expected_ms = effective_delay_s(BANDWIDTH_HZ, ZETA, DELAY_SAMPLES * H, H) * 1e3  # ZOH -> includes h/2
    assert expected_ms == pytest.approx(9.127, abs=1e-3)
    assert rig_fr.delay_ms == pytest.approx(expected_ms, abs=0.5)
    assert rig_fr.bandwidth_hz == pytest.approx(BANDWIDTH_HZ, abs=3.0)
    assert rig_fr.band_hz == (2.0, 40.0)
    assert rig_fr.f_hz[0] > 0.0 and rig_fr.f_hz[-1] <= 80.0
    assert np.diff(rig_fr.f_hz)[0] == pytest.approx(1000.0 / 2048)  # default ~0.5 Hz resolution
    in_band = (rig_fr.f_hz >= 2.0) & (rig_fr.f_hz <= 40.0)
    assert np.all(rig_fr.coherence[in_band] > 0.99)


def test_known_rig_matches_model_through_same_estimator(rig_fr):
    """Like for like: the analytic model evaluated through the same band-averaged phase-delay estimator."""
    model = model_frequency_response(rig_fr.f_hz, BANDWIDTH_HZ, ZETA, DELAY_SAMPLES * H, H)
    assert rig_fr.delay_ms == pytest.approx(model.delay_ms, abs=0.05)
    assert rig_fr.bandwidth_hz == pytest.approx(model.bandwidth_hz, abs=0.3)
    in_band = (rig_fr.f_hz >= 2.0) & (rig_fr.f_hz <= 40.0)
    np.testing.assert_allclose(np.abs(rig_fr.H[in_band]), np.abs(model.H[in_band]), rtol=0.01)
    np.testing.assert_allclose(rig_fr.phase_deg[in_band], model.phase_deg[in_band], atol=1.0)


def test_pure_delay_six_samples(demand):
    fr = frequency_response(demand, _delayed(demand, 6), H)
    assert fr.delay_ms == pytest.approx(6.0, abs=0.05)
    in_band = (fr.f_hz >= 2.0) & (fr.f_hz <= 40.0)
    np.testing.assert_allclose(np.abs(fr.H[in_band]), 1.0, rtol=0.01)
    assert math.isnan(fr.bandwidth_hz)  # |H| = 1 throughout: -3 dB never reached
    # phase is the straight line -360 f dt of thesis Fig. 6-5
    np.testing.assert_allclose(fr.phase_deg[in_band], -360.0 * fr.f_hz[in_band] * 6e-3, atol=0.5)


def test_measurement_noise_barely_moves_delay(demand, rig_response, rig_fr):
    rng = np.random.default_rng(42)
    noisy = rig_response + 0.1 * np.sqrt(np.mean(rig_response**2)) * rng.standard_normal(rig_response.size)
    fr = frequency_response(demand, noisy, H)
    assert abs(fr.delay_ms - rig_fr.delay_ms) < 0.3
    assert fr.bandwidth_hz == pytest.approx(rig_fr.bandwidth_hz, abs=1.0)


def test_uncorrelated_response_raises(demand):
    noise = 1e-3 * np.random.default_rng(7).standard_normal(demand.size)
    with pytest.raises(ValueError, match="excitation too weak or response incoherent in band"):
        frequency_response(demand, noise, H)


def test_input_validation(demand):
    with pytest.raises(ValueError, match="same length"):
        frequency_response(demand, demand[:-1], H)
    with pytest.raises(ValueError, match="band_hz"):
        frequency_response(demand, demand, H, band_hz=(40.0, 2.0))


# ----------------------------------------------------------------------------------------------------------------------
# Output
# ----------------------------------------------------------------------------------------------------------------------
def test_points_and_as_dict_are_json_serialisable(rig_fr):
    pts = rig_fr.points()
    assert len(pts) == rig_fr.f_hz.size
    assert all(set(p) == POINT_KEYS for p in pts)
    assert all(type(v) is float for p in pts for v in p.values())
    p = pts[10]
    assert p["delay_ms"] == pytest.approx(-p["phase_deg"] / (360.0 * p["f_hz"]) * 1e3)
    assert p["magnitude_db"] == pytest.approx(20.0 * math.log10(p["magnitude"]))

    d = rig_fr.as_dict()
    assert set(d) == {"delay_ms", "bandwidth_hz", "band_hz", "points"}
    assert d["band_hz"] == [2.0, 40.0]
    assert type(d["delay_ms"]) is float and type(d["bandwidth_hz"]) is float
    back = json.loads(json.dumps(d, allow_nan=False))
    assert back["delay_ms"] == pytest.approx(rig_fr.delay_ms)
    assert len(back["points"]) == len(pts)


def test_plot_writes_png(tmp_path, rig_fr):
    model = model_frequency_response(rig_fr.f_hz, BANDWIDTH_HZ, ZETA, DELAY_SAMPLES * H, H)
    path = tmp_path / "fig_6_5.png"
    plot_frequency_response(rig_fr, path, reference=model)
    data = path.read_bytes()
    assert len(data) > 1000 and data[:8] == b"\x89PNG\r\n\x1a\n"
    path2 = tmp_path / "no_ref.png"
    plot_frequency_response(rig_fr, str(path2), title="")
    assert path2.stat().st_size > 1000
