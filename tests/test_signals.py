"""mr_analysis.signals reads any rosbag2 bag: ours (MCAP and sqlite3), one shaped like ``ros2 bag record -a``
(tests/mrs_testing/ros2_record.py), and a genuine ``ros2 bag record`` recording (tests/fixtures/ros2_talker)."""

import pathlib

import numpy as np
import pytest

from mr_analysis.bags import BagWriter
from mr_analysis.signals import (
    MissingTopicsError,
    Signal,
    UnsupportedTopicError,
    common_span,
    on_time_base,
    read_signals,
    uniform_times,
    zero_phase_lowpass,
)
from mrs_testing.ros2_record import write_recorded_bag

TALKER = pathlib.Path(__file__).parent / "fixtures" / "ros2_talker"
H = 1e-3
N = 400
PHASE = np.arange(N) * 0.05
SERIES = {"damper/displacement": 1e-3 * np.sin(PHASE), "damper/force": 100.0 * np.cos(PHASE),
          "plant/body_acceleration": np.arange(N, dtype=float)}


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_reads_our_bags_with_or_without_slash(tmp_path, storage):
    bag = tmp_path / "ours"
    with BagWriter(bag, storage) as w:
        w.write_series(SERIES, H, {"damper/force": "damper"})
    sig = read_signals(bag, ["/damper/force", "damper/displacement"])
    assert set(sig) == {"damper/force", "damper/displacement"}
    np.testing.assert_allclose(sig["damper/force"].t, np.arange(N) * H, atol=1e-12)
    np.testing.assert_array_equal(sig["damper/force"].values, SERIES["damper/force"])
    np.testing.assert_array_equal(sig["damper/displacement"].values, SERIES["damper/displacement"])


def test_reads_a_ros2_bag_record_bag_and_skips_the_rest(tmp_path):
    """/rosout, /parameter_events and /events/write_split are skipped undecoded: the recorder's
    rosbag2_interfaces/msg/WriteSplitEvent is not even in the reader's type store."""
    bag = write_recorded_bag(tmp_path / "rec", SERIES, H, np.random.default_rng(0), {"damper/force": "damper"})
    sig = read_signals(bag, ["damper/force", "damper/displacement"])
    np.testing.assert_array_equal(sig["damper/force"].values, SERIES["damper/force"])
    t = sig["damper/force"].t
    assert np.all(np.diff(t) > 0) and np.std(np.diff(t)) > 1e-6          # receive times, jittered
    assert not np.array_equal(sig["damper/displacement"].t, t)            # and independent per topic
    assert abs(np.mean(np.diff(t)) - H) < 1e-6


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_a_genuine_ros2_bag_record_recording(storage):
    """The rosbag2 project's talker recording: read, its topics named when ours are missing, its String topic
    refused as a type this module does not read."""
    bag = TALKER / storage
    with pytest.raises(MissingTopicsError) as err:
        read_signals(bag, ["damper/force"])
    text = str(err.value)
    for name in ("damper/force", "/topic (std_msgs/msg/String)", "/rosout (rcl_interfaces/msg/Log)",
                 "/parameter_events (rcl_interfaces/msg/ParameterEvent)", str(bag)):
        assert name in text
    with pytest.raises(UnsupportedTopicError, match=r"/topic is std_msgs/msg/String; readable types: std_msgs/msg/"
                                                     r"Float64 \(data\)"):
        read_signals(bag, ["/topic"])


def test_missing_and_empty_topics_are_named(tmp_path):
    bag = write_recorded_bag(tmp_path / "rec", SERIES, H, np.random.default_rng(0), {})
    with pytest.raises(MissingTopicsError) as err:   # /parameter_events has messages, /events/write_split none
        read_signals(bag, ["damper/force", "damper/velocity", "/events/write_split"])
    assert err.value.missing == ("damper/velocity", "events/write_split")
    assert "/rosout (rcl_interfaces/msg/Log)" in str(err.value)
    with pytest.raises(FileNotFoundError, match="not a rosbag2 bag"):
        read_signals(tmp_path, ["damper/force"])


def test_several_bags_are_merged_in_time(tmp_path):
    first, second = tmp_path / "a", tmp_path / "b"
    with BagWriter(first) as w:
        w.write_series({"damper/force": np.ones(5)}, H, {})
    with BagWriter(second) as w:
        w.write_series({"damper/force": 2.0 * np.ones(5)}, 2 * H, {})
    sig = read_signals([first, second], ["damper/force"])["damper/force"]
    assert sig.t.tolist() == sorted(sig.t.tolist()) and len(sig.t) == 10


def test_on_time_base_interpolates_and_trims():
    sig = {"a": Signal(np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.0, 10.0, 20.0, 30.0])),
           "b": Signal(np.array([0.5, 1.5, 2.5]), np.array([5.0, 15.0, 25.0]))}
    assert common_span(sig) == (0.5, 2.5)
    t, v = on_time_base(sig, "a")
    assert t.tolist() == [1.0, 2.0]
    np.testing.assert_allclose(v["b"], [10.0, 20.0])
    t, v = on_time_base(sig, uniform_times(sig, 0.5))
    np.testing.assert_allclose(t, [0.5, 1.0, 1.5, 2.0, 2.5])
    np.testing.assert_allclose(v["a"], 10 * t)
    with pytest.raises(ValueError, match="reference topic"):
        on_time_base(sig, "c")


def test_zero_phase_lowpass():
    t = np.arange(4000) * H
    slow, fast = np.sin(2 * np.pi * 5 * t), np.sin(2 * np.pi * 300 * t)
    y = zero_phase_lowpass(slow + fast, H, 50.0)
    np.testing.assert_allclose(y[500:-500], slow[500:-500], atol=2e-3)   # no lag on the 5 Hz part
    with pytest.raises(ValueError, match="Nyquist"):
        zero_phase_lowpass(slow, H, 600.0)
