"""Suspension performance metrics (thesis Secs. 5.5.2 and 5.6.1), one implementation for every path.

RMS body acceleration (ride comfort), RMS dynamic tyre force (road holding), RMS suspension
working space, and their peaks, over the samples after ``skip_s`` (the start-up transient)::

    rms = sqrt(sum_k x_k^2 / count),   peak = max_k |x_k|,   k >= round(skip_s / h)

The running sums are kept by :func:`accumulate`, the one definition of both: :class:`StreamingMetrics`
calls it step by step (the engine's numpy loop), the compiled loop (:mod:`mr_sim.compiled_loop`) calls
its numba compilation inside the loop, and :func:`metrics_from_series` feeds it whole histories sample
by sample, so a bag analysed afterwards and a run streamed while it goes give the same numbers.
"""

from __future__ import annotations

import numpy as np

from mr_core import kernels

#: metric prefix -> topic
SIGNALS = {
    "body_acc": "plant/body_acceleration",
    "tyre_force": "plant/tyre_force",
    "travel": "plant/suspension_travel",
}


@kernels.kernel
def accumulate(sq: np.ndarray, peak: np.ndarray, x: np.ndarray) -> None:
    """Add one sample ``x`` (signals, batch) to the sums of squares ``sq`` and the peak magnitudes ``peak``."""
    sq += x * x
    peak[:] = np.maximum(peak, np.abs(x))


class StreamingMetrics:
    """The metrics accumulated one step at a time (memory independent of duration).

    ``sq`` and ``peak`` hold, per signal (row, in ``signals`` order) and batch element, the running
    sum of squares and peak magnitude; a compiled loop may accumulate into them directly (with
    :func:`accumulate`) and then call :meth:`absorb`.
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
            sample = np.array([np.broadcast_to(values[t], self.sq.shape[1:]) for t in self.signals.values()],
                              dtype=float).reshape(self.sq.shape)
            accumulate.py_func(self.sq, self.peak, sample)
        self.k += 1

    def absorb(self, samples: int) -> None:
        """Account for ``samples`` further samples accumulated into ``sq``/``peak`` by someone else."""
        self.count += max(0, self.k + samples - max(self.k, self.start))
        self.k += samples

    def result(self) -> dict:
        if self.count == 0:
            raise ValueError(f"no samples after the skip time (sample {self.start}; the run has {self.k})")
        out = {}
        for j, key in enumerate(self.signals):
            out[f"rms_{key}"] = _scalar(np.sqrt(self.sq[j] / self.count))
            out[f"peak_{key}"] = _scalar(self.peak[j])
        return out


def metrics_from_series(series: dict[str, np.ndarray], h: float, skip_s: float) -> dict:
    """Metrics from histories of shape (samples,) or (samples, batch); sample k is at k h.

    Each signal counts its own samples (a recorded bag may hold more of one topic than of another).
    """
    start = int(round(skip_s / h))
    out = {}
    for topic in (t for t in SIGNALS.values() if t in series):
        x = np.asarray(series[topic], dtype=float)
        if x.shape[0] <= start:
            raise ValueError(f"no samples after skip_s = {skip_s} s on {topic}")
        rows = x.reshape(x.shape[0], 1, -1)  # (samples, one signal, batch)
        metrics = StreamingMetrics(h, skip_s, rows.shape[2], topics={topic})
        for sample in rows[start:]:
            accumulate.py_func(metrics.sq, metrics.peak, sample)
        metrics.absorb(rows.shape[0])
        out.update(metrics.result())
    return out


def _scalar(x: np.ndarray):
    return float(np.reshape(x, ())) if np.size(x) == 1 else x
