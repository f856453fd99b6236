"""The compiled step of the record-replaying sources (PSD road, filtered noise, CSV replay).

Each of them generates or reads one record of displacement and velocity samples at reset and
publishes sample ``k`` at ``t_k``; past the record's end it wraps around (periodic records) or
holds the last sample (a measured file).  :func:`replay_kernel` is that step compiled by numba
(:mod:`mr_core.kernels`); the sample counter is a one-element array the kernel advances in place.
"""

from __future__ import annotations

import numpy as np

from mr_core import kernels


def replay(counter: np.ndarray, displacement: np.ndarray, velocity: np.ndarray, wrap: bool) -> kernels.Kernel:
    """The kernel replaying the 1-D records from ``counter[0]`` on."""
    return kernels.Kernel(replay_kernel, (counter, np.ascontiguousarray(displacement, dtype=float),
                                          np.ascontiguousarray(velocity, dtype=float), np.array([wrap])))


@kernels.kernel
def replay_kernel(state, inputs, outputs, h):
    """Advance the counter one sample and publish that sample, wrapped or held at the record end."""
    counter, displacement, velocity, wrap = state
    counter[0] += 1
    last = displacement.size - 1
    k = counter[0] % displacement.size if wrap[0] else min(counter[0], last)
    x, v = displacement[k], velocity[k]
    out_x, out_v = outputs
    for i in range(out_x.size):
        out_x[i] = x
        out_v[i] = v
