"""Control laws for the MR damper and its benchmarks (thesis Secs. 5.3, 5.5.1 and 5.6.2).

All laws are memoryless maps of the measured velocities (and, for feedback linearisation, the
measured damper force).  With v_c the body (isolated mass) velocity, v_w the wheel (base)
velocity and v_rel = v_c - v_w the damper extension rate, the modified skyhook reference
velocity is ``s = alpha v_rel + (1 - alpha) v_c`` (Eq. 5-8; alpha = 0 is pure skyhook, alpha = 1
viscous).  Damper force F > 0 resists extension, so F v_rel > 0 is dissipation.

* on/off (modified) skyhook, Eqs. 5-3/5-4 and 5-9/5-10 (DESIGN errata for Eq. 5-10)::

      I = I_max  if s v_rel > 0,   else 0

* set-points: linearised viscous F_d = D v_rel (Eq. 5-1), linearised (modified) skyhook
  F_d = D s (Eqs. 5-2, 5-8), realised by the semi-active force generator (Sec. 5.3,
  Fig. 5-3(a)) with feed-forward gain G and feedback gain B::

      I = clip(G (|F_d| + B (|F_d| - |F|)), 0, I_max)   if F_d v_rel > 0,   else 0

* fully active (modified) skyhook, Eqs. 5-5/5-11: F = D s from an ideal force actuator;
* ideal semi-active (modified) skyhook, Eqs. 5-6/5-7 and 5-12/5-13 with the DESIGN errata::

      F = D s   if (D s) v_rel > 0,   else 0

Vectorised over the batch axis, and jitable (:func:`mr_core.kernels.jitable`): :func:`law` runs
every strategy of :mod:`mr_controllers.controller` on ``(n,)`` arrays in the numpy step and per
batch element in the compiled law :func:`law_kernel`, one implementation for both paths.
"""

from __future__ import annotations

import numpy as np

from mr_core import kernels

FORCE_GENERATOR = ("linearised", "linearised_skyhook", "linearised_modified_skyhook")
FULLY_ACTIVE = ("fully_active_skyhook", "fully_active_modified_skyhook")
IDEAL_SEMIACTIVE = ("ideal_semiactive_skyhook", "ideal_semiactive_modified_skyhook")
#: The controller's strategies (table in :mod:`mr_controllers.controller`); :func:`law` takes their index.
STRATEGIES = ("passive", "open_loop", "onoff_skyhook", *FORCE_GENERATOR, *FULLY_ACTIVE, *IDEAL_SEMIACTIVE)
#: The strategies that honour ``alpha`` (Eqs. 5-8 to 5-13); the plain skyhook ones use alpha = 0.
HONOURS_ALPHA = tuple(s for s in STRATEGIES if s.endswith("modified_skyhook") or s == "onoff_skyhook")

_OPEN_LOOP, _ONOFF, _LINEARISED = (STRATEGIES.index(s) for s in ("open_loop", "onoff_skyhook", "linearised"))
_FG = tuple(STRATEGIES.index(s) for s in FORCE_GENERATOR)
_FA = tuple(STRATEGIES.index(s) for s in FULLY_ACTIVE)
_IS = tuple(STRATEGIES.index(s) for s in IDEAL_SEMIACTIVE)


@kernels.jitable
def modified_skyhook_velocity(v_c: np.ndarray, v_rel: np.ndarray, alpha) -> np.ndarray:
    """The modified skyhook reference velocity ``alpha v_rel + (1 - alpha) v_c`` (Eq. 5-8), m/s."""
    return alpha * v_rel + (1.0 - alpha) * v_c


@kernels.jitable
def onoff_current(v_c: np.ndarray, v_rel: np.ndarray, alpha, i_max) -> np.ndarray:
    """On/off modified skyhook current, Eqs. 5-9/5-10 (5-3/5-4 at alpha = 0), A."""
    s = modified_skyhook_velocity(v_c, v_rel, alpha)
    return kernels.where(s * v_rel > 0.0, i_max, 0.0)


@kernels.jitable
def force_generator_current(f_demand: np.ndarray, f_measured: np.ndarray, v_rel: np.ndarray, G, B,
                            i_max) -> np.ndarray:
    """Semi-active force generator of Sec. 5.3 / Fig. 5-3(a): the coil current, A.

    Feed-forward ``G |F_d|`` plus feedback ``G B (|F_d| - |F|)`` when the demand is dissipative
    (``F_d v_rel > 0``, quadrants 1 and 3 of Fig. 5-4); otherwise the damper stays off.
    """
    mag = np.abs(f_demand)
    current = np.minimum(np.maximum(G * (mag + B * (mag - np.abs(f_measured))), 0.0), i_max)
    return kernels.where(f_demand * v_rel > 0.0, current, 0.0)


@kernels.jitable
def semi_active_clip(f_demand: np.ndarray, v_rel: np.ndarray) -> np.ndarray:
    """An ideal semi-active device: the demand where dissipative, zero otherwise (Eqs. 5-6/5-7), N."""
    return kernels.where(f_demand * v_rel > 0.0, f_demand, 0.0)


@kernels.jitable
def law(code: int, alpha, i_max, i_ol, D, G, B, v_c, v_rel, force) -> tuple:
    """Strategy ``STRATEGIES[code]``: ``(current command, force demand)`` (A, N) for the velocities and the
    measured damper force; the caller passes ``alpha`` = 0 for the strategies not in :data:`HONOURS_ALPHA`."""
    if code == _ONOFF:
        return onoff_current(v_c, v_rel, alpha, i_max), 0.0
    s = v_rel if code == _LINEARISED else modified_skyhook_velocity(v_c, v_rel, alpha)
    if code in _FG:
        f_d = D * s
        return force_generator_current(f_d, force, v_rel, G, B, i_max), f_d
    if code in _FA:
        return 0.0, D * s
    if code in _IS:
        return 0.0, semi_active_clip(D * s, v_rel)
    if code == _OPEN_LOOP:
        return i_ol, 0.0
    return 0.0, 0.0


@kernels.jitable
def supervised_law(code: int, alpha, i_max, i_ol, D, G, B, fallback, v_c, v_rel, force, fault) -> tuple:
    """:func:`law`, or ``(fallback, 0)`` where the estimator reports a sensor fault (``fault`` > 0): the passive
    fail-safe current and no force demand, since the velocities the law needs are not to be trusted."""
    current, demand = law(code, alpha, i_max, i_ol, D, G, B, v_c, v_rel, force)
    return kernels.where(fault > 0.0, fallback, current), kernels.where(fault > 0.0, 0.0, demand)


@kernels.kernel
def law_kernel(state, inputs, outputs, h):
    """:func:`supervised_law` per batch element (compiled by numba): the controller's step without virtual-sensor
    delays."""
    code, alpha, i_max, i_ol, gain_d, gain_g, gain_b, fallback = state
    v_c, _, v_rel, force, fault = inputs
    current, demand = outputs
    for i in range(v_c.size):
        current[i], demand[i] = supervised_law(code[0], alpha[i], i_max[i], i_ol[i], gain_d[i], gain_g[i], gain_b[i],
                                               fallback[i], v_c[i], v_rel[i], force[i], fault[i])
