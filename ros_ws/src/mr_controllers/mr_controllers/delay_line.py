"""Integer-sample delay lines, batched: the virtual sensors of thesis Sec. 6.3.2 (Fig. 6-6).

In a HILS test the rig's actuator lags the simulated displacement by its effective delay
(about 6 ms, Fig. 6-5), so a controller fed with the simulated states would pre-empt the damper
it controls, which no real vehicle's sensors allow.  Delaying the controller's kinematic inputs
(linearised and linearised skyhook control) or its current demand (on/off skyhook) by the same
time puts set-point and measured force back in phase::

    y_k = u_(k - d),   d = delay / h   (an integer number of exchange steps)
"""

from __future__ import annotations

import numpy as np

from mr_core.block import ParameterError


def delay_samples(delay_s: float, h: float, name: str) -> int:
    """``delay_s`` as a whole number of steps of ``h``, or a clear error."""
    d = round(delay_s / h)
    if abs(d * h - delay_s) > 1e-9 * max(h, delay_s):
        raise ParameterError(f"controller: parameter '{name}' = {delay_s} s is invalid; allowed: a whole multiple "
                             f"of the exchange step h = {h} s (e.g. {d * h:g})")
    return d


class DelayLine:
    """``d``-step delay of a ``(batch,)`` signal, initially holding ``initial``."""

    def __init__(self, d: int, initial: np.ndarray) -> None:
        self.d = d
        self.buf = np.repeat(np.asarray(initial, dtype=float)[None, :], max(d, 1), axis=0)
        self.i = 0

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """``y_k`` for the input ``u_k``, then ``u_k`` stored: :meth:`peek` and :meth:`push`."""
        out = self.peek(u)
        self.push(u)
        return out

    def peek(self, u: np.ndarray) -> np.ndarray:
        """``y_k = u_(k - d)`` for the input ``u_k``, without storing it."""
        return u if self.d == 0 else self.buf[self.i].copy()

    def push(self, u: np.ndarray) -> None:
        """Store ``u_k`` (the line moves on one step)."""
        if self.d:
            self.buf[self.i] = u
            self.i = (self.i + 1) % self.d
