"""Sinusoidal damper test, the pure part of ``mrs damper-fv``.

Drives :class:`~mr_damper_model.dynamic_damper.MRDamper` at constant current with the piston
motion of a servohydraulic sine test (thesis Fig. 2-7 and Fig. 5-2)::

    x(t) = A sin(2 pi f t)   [m],   v(t) = 2 pi f A cos(2 pi f t)   [m/s]

and returns the last full cycle, from which the energy dissipated per cycle, ``E = closed
integral of F dx`` (J, positive when the damper dissipates), is computed and the force/velocity
and force/displacement loops are drawn (:mod:`mr_damper_model.sine_response_plots`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from mr_damper_model.dynamic_damper import MRDamper


def sine_response(current_A: float, freq_hz: float, amp_mm: float, params: Mapping | None = None,
                  cycles: int = 5, h: float = 1e-4) -> dict:
    """Run ``cycles`` periods of the sine test and return the last one.

    ``current_A`` in [0, 2] A, ``freq_hz`` in (0, 200] Hz, ``amp_mm`` in (0, 50] mm; ``params``
    are MRDamper parameters.  ``h`` (s) is the largest step: it is shortened so that a period is
    a whole number of steps and the returned cycle closes.  Returns ``{"t", "x", "v", "F"}``:
    arrays of the last period including both ends, in s, m, m/s and N.
    """
    if not 0.0 <= current_A <= 2.0:
        raise ValueError(f"current_A = {current_A!r} A is outside [0, 2] A")
    if not 0.0 < freq_hz <= 200.0:
        raise ValueError(f"freq_hz = {freq_hz!r} Hz is outside (0, 200] Hz")
    if not 0.0 < amp_mm <= 50.0:
        raise ValueError(f"amp_mm = {amp_mm!r} mm is outside (0, 50] mm")
    if int(cycles) != cycles or cycles < 1:
        raise ValueError(f"cycles = {cycles!r} must be a whole number >= 1")
    if not 0.0 < h <= 0.1 / freq_hz:
        raise ValueError(f"h = {h!r} s must be in (0, 0.1 / freq_hz] s")
    per_cycle = math.ceil(1.0 / (freq_hz * h))
    h = 1.0 / (freq_hz * per_cycle)
    omega, amp = 2.0 * math.pi * freq_hz, amp_mm * 1e-3
    t = np.arange(int(cycles) * per_cycle + 1) * h
    x, v = amp * np.sin(omega * t), amp * omega * np.cos(omega * t)
    damper = MRDamper()
    force = np.empty_like(t)
    damper.reset(params)
    current = np.array([float(current_A)])
    for k in range(t.size):  # direct-feedthrough: the force of sample k from the motion of sample k
        inputs = {"damper/displacement": x[k:k + 1], "damper/velocity": v[k:k + 1], "damper/current_cmd": current}
        force[k] = damper.output(inputs, h)["damper/force"][0]
        damper.step(inputs, h)
    last = slice(t.size - per_cycle - 1, None)
    return {"t": t[last], "x": x[last], "v": v[last], "F": force[last]}


def summary(resp: Mapping[str, np.ndarray]) -> dict:
    """Peak forces (N), peak |velocity| (m/s) and energy dissipated per cycle (J, trapezoidal)."""
    f, x = resp["F"], resp["x"]
    energy = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(x)))
    return {"max_force_N": float(np.max(f)), "min_force_N": float(np.min(f)),
            "max_velocity_mps": float(np.max(np.abs(resp["v"]))), "energy_per_cycle_J": energy}
