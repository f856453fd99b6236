"""Tests of the rig channel calibration (engineering units <-> converter units) and its file validation."""

import pathlib

import numpy as np
import pytest
import yaml

from hils_bridge.calibration import (
    CHANNELS,
    SOURCE_FILE,
    Calibration,
    CalibrationError,
    Channel,
    load_calibration,
)

SHIPPED = {  # the thesis Sec. 6.2 rig: +/-10 V, 50 mm LVDT, 25 kN load cell, 6 A amplifier
    "displacement_demand": (-0.05, 0.05),
    "current_demand": (-6.0, 6.0),
    "displacement": (-0.05, 0.05),
    "force": (-25000.0, 25000.0),
    "current": (-6.0, 6.0),
}


def default_doc() -> dict:
    return yaml.safe_load(SOURCE_FILE.read_text())


def write(tmp_path: pathlib.Path, doc, name="cal.yaml") -> pathlib.Path:
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else yaml.safe_dump(doc))
    return path


def with_channel(**changes) -> dict:
    """The shipped document with channel entries replaced (None removes a channel)."""
    doc = default_doc()
    for name, spec in changes.items():
        if spec is None:
            del doc["channels"][name]
        else:
            doc["channels"][name] = spec
    return doc


# ----------------------------------------------------------------------------------------------------------------------
# The shipped file and the conversions
# ----------------------------------------------------------------------------------------------------------------------
def test_shipped_file_loads():
    for cal in (load_calibration(), load_calibration(""), load_calibration(SOURCE_FILE)):
        assert isinstance(cal, Calibration)
        assert set(cal.channels) == set(CHANNELS)
        for name, (lo, hi) in SHIPPED.items():
            assert cal[name].unit == "V"
            assert (cal[name].min, cal[name].max) == (-10.0, 10.0)
            assert cal[name].si_range() == pytest.approx((lo, hi), rel=1e-12)
    assert load_calibration(SOURCE_FILE).source == str(SOURCE_FILE)
    assert load_calibration()["force"].gain == 4.0e-4


@pytest.mark.parametrize("name", CHANNELS)
def test_round_trip_in_range(name):
    ch = load_calibration()[name]
    lo, hi = ch.si_range()
    x = np.linspace(lo, hi, 1001)
    raw, over = ch.to_channel(x)
    assert not over.any()
    np.testing.assert_allclose(ch.to_si(raw), x, rtol=1e-12, atol=1e-12 * max(abs(lo), abs(hi)))
    np.testing.assert_allclose(raw, ch.gain * x + ch.offset, rtol=1e-15, atol=1e-15)
    assert ch.to_si(ch.to_channel(0.0)[0]) == 0.0


def test_round_trip_with_offset_and_negative_gain(tmp_path):
    doc = with_channel(force={"gain": -2.0e-4, "offset": 1.5, "min": -10.0, "max": 10.0, "unit": "V"},
                       displacement={"gain": 150.0, "offset": -2.5, "min": -10.0, "max": 10.0})
    cal = load_calibration(write(tmp_path, doc))
    f = cal["force"]
    assert f.si_range() == pytest.approx((-42500.0, 57500.0))
    x = np.linspace(-42500.0, 57500.0, 501)
    raw, over = f.to_channel(x)
    assert not over.any()
    np.testing.assert_allclose(f.to_si(raw), x, rtol=1e-12, atol=1e-12 * 57500.0)
    assert cal["displacement"].unit == "V"  # the default unit
    assert cal["displacement"].to_channel(0.0)[0] == -2.5


def test_counts_channel_rounds_to_integers(tmp_path):
    doc = with_channel(displacement={"gain": 327670.0, "offset": 0.0, "min": -32768, "max": 32767, "unit": "counts"})
    cal = load_calibration(write(tmp_path, doc))
    ch = cal["displacement"]
    assert ch.unit == "counts"
    x = np.random.default_rng(1).uniform(-0.0999, 0.0999, 2000)
    raw, over = ch.to_channel(x)
    assert not over.any()
    np.testing.assert_array_equal(raw, np.round(raw))
    np.testing.assert_array_equal(raw, np.round(327670.0 * x))
    # one count of quantisation: |error| <= half a count
    assert np.abs(ch.to_si(raw) - x).max() <= 0.5 / 327670.0 * (1 + 1e-9)
    assert np.abs(ch.to_si(raw) - x).max() > 0.4 / 327670.0
    # a rounded value is not over range
    assert not ch.to_channel(32767.4 / 327670.0)[1]
    assert ch.to_channel(32767.4 / 327670.0)[0] == 32767.0


def test_over_range_is_clipped_and_reported():
    cal = load_calibration()
    for name, (lo, hi) in SHIPPED.items():
        ch = cal[name]
        x = np.array([lo * 1.5, lo, 0.5 * lo, 0.0, 0.5 * hi, hi * (1 - 1e-12), hi * 1.0001, hi * 10])
        raw, over = ch.to_channel(x)
        np.testing.assert_array_equal(over, [True, False, False, False, False, False, True, True])
        assert raw[0] == -10.0 and raw[-1] == 10.0 and raw[-2] == 10.0
        assert np.all((raw >= ch.min) & (raw <= ch.max))
        np.testing.assert_allclose(ch.to_si(raw[[0, -1]]), [lo, hi], rtol=1e-12)


def test_counts_over_range(tmp_path):
    doc = with_channel(force={"gain": 1.0, "offset": 0.0, "min": -2048, "max": 2047, "unit": "counts"})
    ch = load_calibration(write(tmp_path, doc))["force"]
    raw, over = ch.to_channel([-3000.0, -2048.2, 2046.6, 2047.6, 5000.0])
    np.testing.assert_array_equal(raw, [-2048, -2048, 2047, 2047, 2047])
    np.testing.assert_array_equal(over, [True, False, False, True, True])


def test_channel_is_a_plain_value_object():
    ch = Channel("force", gain=2.0, offset=1.0, min=-5.0, max=5.0)
    raw, over = ch.to_channel([1.0, 3.0])
    np.testing.assert_array_equal(raw, [3.0, 5.0])
    np.testing.assert_array_equal(over, [False, True])
    assert ch.si_range() == (-3.0, 2.0)


# ----------------------------------------------------------------------------------------------------------------------
# Bad files
# ----------------------------------------------------------------------------------------------------------------------
def assert_error(path, *parts):
    with pytest.raises(CalibrationError) as info:
        load_calibration(path)
    msg = str(info.value)
    assert str(path) in msg, msg
    for part in parts:
        assert part in msg, f"{part!r} not in {msg!r}"
    return msg


def test_missing_channel(tmp_path):
    path = write(tmp_path, with_channel(force=None))
    msg = assert_error(path, "missing force", "channels must be exactly")
    for name in CHANNELS:
        assert name in msg


def test_unknown_channel(tmp_path):
    doc = with_channel(temperature={"gain": 1.0, "min": -1.0, "max": 1.0})
    msg = assert_error(write(tmp_path, doc), "unknown temperature", "channels must be exactly")
    assert "missing" not in msg
    for name in CHANNELS:
        assert name in msg


def test_unknown_and_missing_together(tmp_path):
    doc = with_channel(current=None, curent={"gain": 1.0, "min": -1.0, "max": 1.0})
    assert_error(write(tmp_path, doc), "missing current", "unknown curent")


def test_unknown_channel_with_a_numeric_name(tmp_path):
    """A YAML key like ``5:`` is an int: still a CalibrationError naming it, not a TypeError."""
    doc = with_channel()
    doc["channels"][5] = {"gain": 1.0, "min": -1.0, "max": 1.0}
    assert_error(write(tmp_path, doc), "unknown 5")


def test_zero_gain(tmp_path):
    doc = with_channel(force={"gain": 0.0, "min": -10.0, "max": 10.0})
    assert_error(write(tmp_path, doc), "channel 'force'", "gain must not be 0")


@pytest.mark.parametrize("lo, hi", [(10.0, 10.0), (10.0, -10.0)])
def test_min_not_below_max(tmp_path, lo, hi):
    doc = with_channel(current={"gain": 1.0, "offset": 10.0, "min": lo, "max": hi})
    assert_error(write(tmp_path, doc), "channel 'current'", "min", "max", "must be below")


@pytest.mark.parametrize("key, value", [("gain", "fast"), ("gain", True), ("gain", [1.0]), ("offset", "zero"),
                                        ("min", None), ("max", float("inf")), ("gain", float("nan"))])
def test_non_numeric_values(tmp_path, key, value):
    spec = {"gain": 200.0, "offset": 0.0, "min": -10.0, "max": 10.0, "unit": "V"}
    spec[key] = value
    assert_error(write(tmp_path, with_channel(displacement=spec)), "channel 'displacement'", f"{key} = ",
                 "allowed: a finite number")


def test_yaml_exponent_without_dot_is_rejected_as_text(tmp_path):
    """YAML 1.1 reads ``4e-4`` as a string: it is reported, not used as a number."""
    text = SOURCE_FILE.read_text().replace("gain: 4.0e-4", "gain: 4e-4")
    assert "gain: 4e-4" in text
    assert_error(write(tmp_path, text), "channel 'force'", "gain = '4e-4'", "allowed: a finite number")


@pytest.mark.parametrize("unit", ["mV", "v", "count", 5])
def test_bad_unit(tmp_path, unit):
    doc = with_channel(current_demand={"gain": 1.0, "min": -10.0, "max": 10.0, "unit": unit})
    assert_error(write(tmp_path, doc), "channel 'current_demand'", f"unit = {unit!r}", "allowed: V, counts")


def test_missing_and_unknown_keys(tmp_path):
    msg = assert_error(write(tmp_path, with_channel(force={"gain": 1.0, "min": -10.0})), "channel 'force'",
                       "needs gain, min, max", "allowed keys")
    for key in ("gain", "offset", "min", "max", "unit"):
        assert key in msg
    assert_error(write(tmp_path, with_channel(force={"gain": 1.0, "min": -1.0, "max": 1.0, "scale": 2.0}), "b.yaml"),
                 "channel 'force'", "allowed keys")
    assert_error(write(tmp_path, with_channel(force=[1.0, -1.0, 1.0]), "c.yaml"), "channel 'force'", "needs gain")


def test_offset_outside_the_range(tmp_path):
    doc = with_channel(force={"gain": 1.0, "offset": 12.0, "min": -10.0, "max": 10.0})
    assert_error(write(tmp_path, doc), "channel 'force'", "offset 12.0", "[-10.0, 10.0]")


@pytest.mark.parametrize("version", [2, "1", None])
def test_wrong_version(tmp_path, version):
    doc = default_doc()
    if version is None:
        del doc["version"]
    else:
        doc["version"] = version
    assert_error(write(tmp_path, doc), "'version: 1'", "'channels:'")


@pytest.mark.parametrize("text", ["version: 1\n", "version: 1\nchannels: [a, b]\n", "- 1\n- 2\n", ""])
def test_not_a_calibration_document(tmp_path, text):
    assert_error(write(tmp_path, text), "'version: 1'", "'channels:' mapping")


def test_unreadable_path(tmp_path):
    assert_error(tmp_path / "nope.yaml", "cannot be read", "No such file")
    assert_error(tmp_path, "cannot be read")  # a directory


def test_invalid_yaml(tmp_path):
    path = write(tmp_path, "version: 1\nchannels: {force: [gain: 1\n")
    assert_error(path, "not valid YAML")
