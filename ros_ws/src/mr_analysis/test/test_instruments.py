"""mr_analysis.instruments: Gaussian noise, 16-bit quantisation to the LSB, saturation at the range."""

import numpy as np
import pytest

from mr_analysis import instruments
from mr_analysis.instruments import Instrument


def test_noise_quantisation_and_clipping():
    inst = Instrument("probe", -1.0, 1.0, 0.01, "V", bits=8)
    assert inst.lsb == pytest.approx(2.0 / 256)
    rng = np.random.default_rng(0)
    y = inst.measure(np.full(20000, 0.1), rng)
    codes = (y - inst.lo) / inst.lsb
    np.testing.assert_allclose(codes, np.rint(codes), atol=1e-9)          # on the LSB grid
    assert y.mean() == pytest.approx(0.1, abs=2 * inst.lsb)
    # noise and uniform quantisation error add in variance
    assert y.std() == pytest.approx(np.hypot(0.01, inst.lsb / np.sqrt(12)), rel=0.05)
    assert inst.measure(np.array([5.0, -5.0]), rng).tolist() == [1.0 - inst.lsb, -1.0]


def test_noise_free_channel_only_quantises():
    inst = Instrument("ideal", 0.0, 10.0, 0.0, "m", bits=4)
    y = inst.measure(np.array([0.0, 0.3, 0.32, 9.9]), np.random.default_rng(0))
    np.testing.assert_allclose(y, [0.0, 0.0, 0.625, 9.375])  # LSB 0.625: 0.3 is code 0.48, 0.32 code 0.51


def test_presets_of_the_thesis_rig():
    assert instruments.PRESSURE_GAUGE.hi == 207e5 and instruments.PRESSURE_GAUGE.bits == 16
    assert instruments.PRESSURE_ABSOLUTE.lo == pytest.approx(1.013e5)
    assert instruments.PRESSURE_ABSOLUTE.hi - instruments.PRESSURE_ABSOLUTE.lo == pytest.approx(207e5)
    assert instruments.LOAD_CELL.lsb == pytest.approx(50e3 / 65536)
    assert instruments.DISPLACEMENT.lsb == pytest.approx(0.1 / 65536)
    for inst in (instruments.PRESSURE_GAUGE, instruments.LOAD_CELL, instruments.DISPLACEMENT, instruments.VELOCITY):
        assert inst.noise_rms > 3 * inst.lsb      # the noise, not the A/D, limits the measurement
    assert set(instruments.DAMPER_RIG) == {"damper/force", "damper/displacement", "damper/velocity"}


def test_measure_all_leaves_other_topics_alone():
    series = {"damper/force": np.zeros(10), "damper/current_cmd": np.ones(10)}
    out = instruments.measure_all(series, instruments.DAMPER_RIG, np.random.default_rng(1))
    np.testing.assert_array_equal(out["damper/current_cmd"], series["damper/current_cmd"])
    assert np.std(out["damper/force"]) > 0.0


@pytest.mark.parametrize("kwargs, match", [
    ({"lo": 1.0, "hi": 1.0}, "hi > lo"), ({"bits": 0}, "bits"), ({"noise_rms": -1.0}, "noise_rms")])
def test_bad_instruments_are_refused(kwargs, match):
    args = {"name": "x", "lo": 0.0, "hi": 1.0, "noise_rms": 0.0, "unit": "", **kwargs}
    with pytest.raises(ValueError, match=match):
        Instrument(**args)
