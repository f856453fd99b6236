"""Annular flow-mode MR valve: Bingham-plastic pressure/flow-rate law (thesis Sec. 3.3.1, 3.5.2).

The valve is an annulus of gap ``h`` and mean diameter ``d`` (circumference ``b = pi d``), with a
total active length ``l_a`` (where the flux crosses the gap) and an inactive length ``l_i``
(beside the coils), thesis Fig. 3-1.  For ``h << d`` it is flow between parallel plates.

Active length: the Buckingham equation (Eq. 3-6).  With ``a = l_a tau_y / h`` (Pa), the
Newtonian drop ``N = 12 mu l_a Q / (b h^3)`` (Pa) and ``x = a / dP``::

    4 x^3 - 3 x + (1 - N / dP) = 0,   i.e.   (1 - 2 x)^2 (1 + x) = N / dP          (Eq. 3-6)

``2 x`` is the fraction of the gap filled by the unsheared plug; the fluid flows only if the
wall shear stress ``h dP / (2 l_a)`` exceeds ``tau_y``, i.e. ``dP > 2 a`` (the yield pressure).
Of the three roots of the cubic ``dP^3 - (3a + N) dP^2 + 4 a^3 = 0`` one is negative and one is
below ``2 a`` (a plug wider than the gap); the physically meaningful, flowing root is the
largest one.  We solve for the sheared fraction ``s = 1 - 2 a / dP`` in [0, 1)::

    psi(s) = a s^2 (3 - s) - N (1 - s) = 0,   psi' = 3 a s (2 - s) + N > 0,   psi'' = 6 a (1 - s) >= 0

``psi`` is increasing and convex on [0, 1] with ``psi(0) = -N <= 0 <= psi(1) = 2 a``: its root is
unique.  Newton's method starts from the thesis' first guess (Eq. 3-7)::

    dP(1) = 3 l_a tau_y / h + 12 mu l_a Q / (b h^3),   i.e.   s(1) = (a + N) / (3 a + N)

where ``psi >= 0`` (it is ``4 a^3 / dP(1)^3 >= 0`` in the cubic), so the iterates decrease
monotonically to the flowing root, quadratically once close (linearly, halving, only near the
double root at Q -> 0).  Iteration stops when the Newton step in ``s`` is below 1e-15; as
``|d ln dP / ds| <= 4`` on the branch used below, ``dP`` is then exact to a relative 1e-14.
The result is ``dP = 2 a / (1 - s)`` for ``s < 1/2`` and ``dP = 2 N / (s^2 (3 - s))`` otherwise
(both exact at the root; the second reduces to ``dP = N`` at ``tau_y = 0``).

Inactive length: Newtonian parallel-plate flow, Eq. 3-6 with ``tau_y = 0``,
``dP_i = 12 mu l_i Q / (b h^3)``.  The valve drop is ``dP = dP_a + dP_i`` (Sec. 3.3.1), odd in ``Q``.

Inverse ``Q(dP, tau_y)``: zero flow (plug) for ``|dP| <= 2 a``.  Otherwise the active drop ``P``
solves ``F(P) = P + (l_i / l_a) phi(P) - |dP| = 0`` with the explicit Buckingham flow rate::

    Q_a(P) = phi(P) / R_a,   phi(P) = (P - 2 a)^2 (P + a) / P^2,   R_a = 12 mu l_a / (b h^3)

``F`` is increasing (``F' = 1 + (l_i / l_a)(1 - (2 a / P)^3) >= 1``) and convex, and
``F(|dP|) >= 0``: Newton from ``P = |dP|`` decreases monotonically to the root (the iterate is
kept >= ``2 a`` as a safeguard against rounding).  It stops at a relative step of 1e-15: the
forward law then returns the given ``dP`` from the returned ``Q`` to a relative 1e-13
(test_mr_valve.py checks 1e-12 on the design grid, and ``Q -> dP -> Q`` to 1e-10 for
``Q >= 1e-6 Q_max``; closer to the plug ``Q ~ (P - 2a)^2`` is ill-conditioned in ``dP``).
No look-up tables: the thesis' interpolated inverse tables (Sec. 3.3.1) are replaced by this.

Performance (Sec. 3.5.2): the control ratio ``lambda = dP(Q, tau_y_max) / dP(Q, 0)`` (Eq. 3-28;
at zero field the whole length is inactive) and the Reynolds number ``Re = rho Q / (mu b)``
(Eq. 3-29).  Erratum: Eq. 3-29 prints ``b = pi l``; with ``b = pi d`` as in Eq. 3-6 it
reproduces Re = 680 of Table 3-3 (and 3644/1955/976 of Table 3-5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mr_core.block import ParamSpec

_STEP_TOL, _MAX_ITER = 1e-15, 200

_SPECS = (
    ParamSpec("gap", 0.6e-3, "annular valve gap h", "m", 1e-6, 0.05),
    ParamSpec("mean_diameter", 0.03, "mean annulus diameter d (b = pi d)", "m", 1e-4, 5.0),
    ParamSpec("active_length", 0.0225, "total active length l_a (all stages)", "m", 1e-6, 10.0),
    ParamSpec("inactive_length", 0.0225, "total inactive length l_i (all stages)", "m", 0.0, 10.0),
    ParamSpec("viscosity", 0.1, "plastic viscosity mu", "Pa s", 1e-4, 100.0),
)


def _yield_stress(tau_y) -> np.ndarray:
    tau = np.asarray(tau_y, dtype=float)
    if np.any(tau < 0.0) or not np.all(np.isfinite(tau)):
        raise ValueError("the yield stress tau_y must be finite and >= 0 Pa")
    return tau


def newtonian_pressure_drop(q, gap, circumference, length, viscosity) -> np.ndarray:
    """Newtonian parallel-plate drop ``12 mu l Q / (b h^3)`` (Pa) at flow rate ``q`` (m^3/s)."""
    return 12.0 * viscosity * length * np.asarray(q, dtype=float) / (circumference * gap ** 3)


def buckingham_flow_rate(dp, tau_y, gap, circumference, length, viscosity) -> np.ndarray:
    """Explicit Buckingham flow rate (m^3/s) at the drop ``dp`` (Pa) over ``length``; 0 below 2 a.

    ``Q = (b h^3 / (12 mu l)) (P - 2a)^2 (P + a) / P^2`` with ``P = |dp|``, ``a = l tau_y / h``; odd in ``dp``.
    """
    dp = np.asarray(dp, dtype=float)
    p = np.abs(dp)
    a = length * _yield_stress(tau_y) / gap
    sheared = np.maximum(p - 2.0 * a, 0.0)
    phi = np.divide(sheared * sheared * (p + a), p * p, out=np.zeros(np.broadcast(p, a).shape), where=p > 0.0)
    return np.sign(dp) * phi * circumference * gap ** 3 / (12.0 * viscosity * length)


def _sheared_fraction(a: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Root s of ``a s^2 (3 - s) = n (1 - s)`` by Newton from the Eq. 3-7 guess (module docstring)."""
    s = np.divide(a + n, 3.0 * a + n, out=np.zeros_like(n), where=n > 0.0)
    for _ in range(_MAX_ITER):
        psi = a * s * s * (3.0 - s) - n * (1.0 - s)
        dpsi = 3.0 * a * s * (2.0 - s) + n
        step = np.divide(psi, dpsi, out=np.zeros_like(s), where=dpsi > 0.0)
        s = s - step
        if np.all(np.abs(step) <= _STEP_TOL):
            return s
    raise RuntimeError("Buckingham equation: Newton iteration did not converge")


def buckingham_pressure_drop(q, tau_y, gap, circumference, length, viscosity) -> np.ndarray:
    """Pressure drop (Pa) over an active ``length``: the flowing root of Eq. 3-6, odd in ``q``.

    Vectorised over broadcast arrays of ``q`` (m^3/s), ``tau_y`` (Pa) and the geometry (m, Pa s).
    As ``q -> 0+`` it tends to the yield pressure ``2 l tau_y / h``; at ``q = 0`` it returns 0 (a
    plugged valve holds any drop up to the yield pressure, see :meth:`AnnularValve.flow_rate`).
    """
    q = np.asarray(q, dtype=float)
    a = length * _yield_stress(tau_y) / gap
    n = newtonian_pressure_drop(np.abs(q), gap, circumference, length, viscosity)
    a, n = np.broadcast_arrays(np.asarray(a, dtype=float), n)
    s = _sheared_fraction(a, n)
    low = 2.0 * a / np.maximum(1.0 - s, 0.5)                    # the branch used for s < 1/2
    high = 2.0 * n / np.maximum(s * s * (3.0 - s), 0.625)       # and for s >= 1/2
    return np.sign(q) * np.where(s < 0.5, low, high)


@dataclass(frozen=True)
class AnnularValve:
    """Annular flow-mode MR valve (thesis Fig. 3-1); see the module docstring.

    ``gap`` h, ``mean_diameter`` d, ``active_length`` l_a and ``inactive_length`` l_i (m, totals
    over all stages) and ``viscosity`` mu (Pa s).  Fields may be 1-D arrays (a batch of valves,
    e.g. a design sweep); they broadcast with the flow and yield-stress arguments.
    """

    gap: float | np.ndarray
    mean_diameter: float | np.ndarray
    active_length: float | np.ndarray
    inactive_length: float | np.ndarray
    viscosity: float | np.ndarray

    def __post_init__(self) -> None:
        for spec in _SPECS:
            object.__setattr__(self, spec.name, spec.check(getattr(self, spec.name), "AnnularValve"))

    @property
    def circumference(self) -> float | np.ndarray:
        """Mean annular circumference b = pi d (m), Eq. 3-6."""
        return np.pi * self.mean_diameter

    def yield_pressure(self, tau_y) -> np.ndarray:
        """Drop ``2 l_a tau_y / h`` (Pa) below which the plug blocks the valve (Q = 0)."""
        return 2.0 * self.active_length * _yield_stress(tau_y) / self.gap

    def pressure_drop(self, q, tau_y) -> np.ndarray:
        """Valve drop dP(Q, tau_y) (Pa): Buckingham over l_a plus Newtonian over l_i; odd in ``q``."""
        active = buckingham_pressure_drop(q, tau_y, self.gap, self.circumference, self.active_length,
                                          self.viscosity)
        return active + newtonian_pressure_drop(q, self.gap, self.circumference, self.inactive_length,
                                                self.viscosity)

    def flow_rate(self, dp, tau_y) -> np.ndarray:
        """Inverse of :meth:`pressure_drop`: Q(dP, tau_y) (m^3/s), zero for ``|dp|`` <= yield pressure.

        The strut's compiled step has a scalar twin of this and :meth:`_active_drop`
        (``oleo_strut._valve_flow``; test_strut_mr_valve.py checks they agree bit for bit): change both.
        """
        dp = np.asarray(dp, dtype=float)
        a = self.active_length * _yield_stress(tau_y) / self.gap
        target = np.maximum(np.abs(dp), 2.0 * a)                # plugged elements sit at P = 2a, Q = 0
        p = self._active_drop(target, np.broadcast_to(a, target.shape))
        return np.sign(dp) * buckingham_flow_rate(p, tau_y, self.gap, self.circumference, self.active_length,
                                                  self.viscosity)

    def _active_drop(self, target: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Active drop P with ``P + (l_i / l_a) phi(P) = target`` by monotone Newton from ``P = target``."""
        ratio = self.inactive_length / self.active_length
        p = target.copy()
        for _ in range(_MAX_ITER):
            u = np.divide(2.0 * a, p, out=np.zeros_like(p), where=p > 0.0)
            s = 1.0 - u
            f = p + ratio * p * s * s * (1.0 + 0.5 * u) - target
            step = f / (1.0 + ratio * s * (1.0 + u + u * u))
            p = np.maximum(p - step, 2.0 * a)
            if np.all(np.abs(step) <= _STEP_TOL * p):
                return p
        raise RuntimeError("valve inverse: Newton iteration did not converge")

    def control_ratio(self, q, tau_y_max) -> np.ndarray:
        """Control ratio lambda = dP(Q, tau_y_max) / dP(Q, 0) (Eq. 3-28), for ``q`` != 0."""
        return self.pressure_drop(q, tau_y_max) / self.pressure_drop(q, 0.0)

    def reynolds(self, q, density: float) -> np.ndarray:
        """Parallel-plate Reynolds number rho |Q| / (mu b) (Eq. 3-29 with the b = pi d erratum)."""
        return density * np.abs(np.asarray(q, dtype=float)) / (self.viscosity * self.circumference)
