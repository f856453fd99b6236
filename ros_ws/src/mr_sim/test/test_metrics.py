"""Metrics: RMS and peaks after the skip time, streamed, from histories and compiled alike."""

import numpy as np
import pytest

from mr_sim.metrics import SIGNALS, StreamingMetrics, accumulate, metrics_from_series


def test_sine_rms_and_streaming_agree():
    h = 1e-3
    t = np.arange(0, 10 + h / 2, h)
    series = {topic: (i + 1) * np.sin(2 * np.pi * 2 * t) for i, topic in enumerate(SIGNALS.values())}
    full = metrics_from_series(series, h, skip_s=1.0)
    assert full["rms_body_acc"] == pytest.approx(1 / np.sqrt(2), rel=1e-3)
    assert full["peak_travel"] == pytest.approx(3.0, rel=1e-6)
    stream = StreamingMetrics(h, 1.0, 1)
    for k in range(t.size):
        stream.update({topic: np.array([v[k]]) for topic, v in series.items()})
    assert stream.result() == full  # one implementation: the same numbers bit for bit


def test_batched_histories_and_skip():
    h = 0.01
    series = {topic: np.r_[np.full(100, 50.0), np.ones(100)] for topic in SIGNALS.values()}
    assert metrics_from_series(series, h, skip_s=1.0)["peak_body_acc"] == 1.0
    batch = {t: np.stack([v, 2 * v], axis=1) for t, v in series.items()}
    np.testing.assert_array_equal(metrics_from_series(batch, h, skip_s=1.0)["rms_travel"], [1.0, 2.0])
    with pytest.raises(ValueError, match="no samples"):
        metrics_from_series(series, h, skip_s=5.0)


def test_compiled_accumulate_equals_numpy():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(50, 3, 4))
    sums = [(np.zeros((3, 4)), np.zeros((3, 4))) for _ in range(2)]
    for sample in x:
        accumulate.py_func(*sums[0], sample)
        accumulate.compiled(*sums[1], sample)
    np.testing.assert_array_equal(sums[0][0], sums[1][0])
    np.testing.assert_array_equal(sums[0][1], sums[1][1])


def test_signals_of_unequal_length():
    """A recorded bag may hold more samples of one topic than another: each signal counts its own."""
    h = 0.01
    series = {"plant/body_acceleration": np.ones(300), "plant/suspension_travel": np.full(250, 2.0)}
    m = metrics_from_series(series, h, skip_s=1.0)
    assert (m["rms_body_acc"], m["rms_travel"]) == (1.0, 2.0) and "rms_tyre_force" not in m
