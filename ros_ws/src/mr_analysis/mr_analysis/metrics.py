"""Comparisons of suspension metrics (thesis Sec. 5.5.2); the metrics themselves are :mod:`mr_sim.metrics`."""

from __future__ import annotations

import numpy as np


def improvement_pct(value, reference):
    """Percentage improvement over a reference (> 0: lower, i.e. better, than the reference)."""
    return 100.0 * (np.asarray(reference) - np.asarray(value)) / np.asarray(reference)
