"""Suspension performance metrics (thesis Secs. 5.5.2 and 5.6.1).

RMS body acceleration (ride comfort), RMS dynamic tyre force (road holding), RMS suspension
working space, and their peaks, over the samples after ``skip_s`` (the start-up transient).
Computed either from whole histories (:func:`metrics_from_series`) or streamed step by step
without keeping histories (:class:`StreamingMetrics`, used by sweeps).
"""

from __future__ import annotations

import numpy as np

#: metric prefix -> topic
SIGNALS = {
    "body_acc": "plant/body_acceleration",
    "tyre_force": "plant/tyre_force",
    "travel": "plant/suspension_travel",
}


def metrics_from_series(series: dict[str, np.ndarray], h: float, skip_s: float) -> dict:
    """Metrics from histories of shape (steps + 1,) or (steps + 1, batch); sample k is at k h."""
    start = int(round(skip_s / h))
    out = {}
    for key, topic in SIGNALS.items():
        if topic not in series:
            continue
        x = np.asarray(series[topic], dtype=float)[start:]
        if x.shape[0] == 0:
            raise ValueError(f"no samples after skip_s = {skip_s} s on {topic}")
        out[f"rms_{key}"] = _scalar(np.sqrt(np.mean(x * x, axis=0)))
        out[f"peak_{key}"] = _scalar(np.max(np.abs(x), axis=0))
    return out


class StreamingMetrics:
    """The same metrics accumulated one step at a time (memory independent of duration).

    ``sq`` and ``peak`` hold, per signal (row, in ``signals`` order) and batch element, the running
    sum of squares and peak magnitude; a compiled loop may accumulate into them directly and then
    call :meth:`absorb`.
    """

    def __init__(self, h: float, skip_s: float, n: int, topics=None) -> None:
        self.start = int(round(skip_s / h))
        self.k = 0
        self.count = 0
        self.signals = {k: t for k, t in SIGNALS.items() if topics is None or t in topics}
        self.sq = np.zeros((len(self.signals), n))
        self.peak = np.zeros((len(self.signals), n))

    def update(self, values: dict[str, np.ndarray]) -> None:
        """Feed the sample of step k (k = 0, 1, ...)."""
        if self.k >= self.start:
            self.count += 1
            for j, topic in enumerate(self.signals.values()):
                x = values[topic]
                self.sq[j] += x * x
                np.maximum(self.peak[j], np.abs(x), out=self.peak[j])
        self.k += 1

    def absorb(self, samples: int) -> None:
        """Account for ``samples`` further samples accumulated into ``sq``/``peak`` by someone else."""
        self.count += max(0, self.k + samples - max(self.k, self.start))
        self.k += samples

    def result(self) -> dict:
        if self.count == 0:
            raise ValueError("no samples after the skip time")
        out = {}
        for j, key in enumerate(self.signals):
            out[f"rms_{key}"] = _scalar(np.sqrt(self.sq[j] / self.count))
            out[f"peak_{key}"] = _scalar(self.peak[j])
        return out


def improvement_pct(value, reference):
    """Percentage improvement over a reference (> 0: lower, i.e. better, than the reference)."""
    return 100.0 * (np.asarray(reference) - np.asarray(value)) / np.asarray(reference)


def _scalar(x: np.ndarray):
    return float(np.reshape(x, ())) if np.size(x) == 1 else x
