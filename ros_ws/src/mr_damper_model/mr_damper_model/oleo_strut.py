"""Oleo-pneumatic (MR) shock strut of thesis Sec. 3.3 (Figs. 3-3, 3-4, Eqs. 3-1 to 3-5, 3-8).

Two fluid chambers are joined by a flow element (the passive orifice of Eq. 3-8 or, later, the
MR valve of Eq. 3-6).  Chamber 2 is swept by the piston head area ``a_2i``; chamber 1 is mixed
with the gas (no dividing piston, so ``P_1 = P_a``) and its total space shrinks by
``(a_2o - a_2i) x``.  With the stroke ``x`` (m, compression positive) and ``Q`` the flow from
chamber 2 to chamber 1 (m^3/s)::

    F_s = (P_2 - P_1) a_2i + P_1 a_2o                                  (3-1)  [N], compression +
    P_1 = P_a = P_a0 (v_a0 / v_a)^m                                    (3-2)  [Pa]
    Q   = dv_1/dt + (v_1 / beta) dP_1/dt                               (3-4)  [m^3/s]
    -Q  = dv_2/dt + (v_2 / beta) dP_2/dt                               (3-5)
    v_1 = v_10 + v_a0 - (a_2o - a_2i) x - v_a,   v_2 = v_20 - a_2i x          [m^3]
    Q   = C_d a_o sqrt(2 |P_2 - P_1| / rho) sign(P_2 - P_1)            (3-8)  (passive orifice)

State equations without an algebraic loop.  The thesis integrates Eq. 3-4 for ``v_1`` and
Eq. 3-5 for ``P_2`` and deduces ``v_a`` and ``P_1`` by geometry (Fig. 3-4).  Equivalently, and
used here, both chamber pressures are the states: differentiating Eq. 3-2,
``dv_a/dt = -(v_a / (m P_1)) dP_1/dt``, so Eqs. 3-4/3-5 become explicit ODEs::

    C_1 dP_1/dt = Q + (a_2o - a_2i) x',   C_1 = v_a / (m P_1) + v_1 / beta   [m^3/Pa]
    C_2 dP_2/dt = a_2i x' - Q,            C_2 = v_2 / beta

``C_1`` is the gas compliance in series with the chamber-1 fluid, ``C_2`` the chamber-2 fluid
compliance; the flow comes from the element given the current pressures, ``Q = flow(P_2 - P_1)``.

Compressibility forms (parameter ``compressibility``):

* ``"full"``: ``v_1``, ``v_2`` are the current volumes, as in Eqs. 3-4/3-5.  Accurate over one
  compression (the landing impact), but the pressures drift over many cycles: each chamber
  conserves its own mass ``rho_i v_i`` while the valve carries the same volume flow ``Q`` out of
  one chamber and into the other at different densities, so the total fluid mass changes by
  ``(rho_1 - rho_2) Q dt`` -- a loss in compression and in rebound alike, of order
  ``|P_2 - P_1| / beta`` of the volume that passes the valve.  The lost fluid leaves more room to
  the gas, so the equilibrium pressure falls cycle by cycle (thesis Sec. 3.3.1: "the pressures
  ... were found to drift when subject to several excitation cycles").
* ``"linear"``: the stiffness terms linearised, ``v_1 / beta = v_10 / beta`` and
  ``v_2 / beta = v_20 / beta`` (the remedy of Sec. 3.3.1).  Then
  ``-v_a(P_1) + (v_10 P_1 + v_20 P_2) / beta - a_2o x`` is exactly conserved, the equilibrium
  pressure is a function of ``x`` alone and there is no drift (``test_oleo_strut.py``: after 20
  cycles of 0-50 mm at 10 Hz, up to 13 MPa across the I-23 orifice, the equilibrium pressure of
  the full form is 6.1 % below ``P_a0``, that of the linear form 1e-14 off).  The price is an oil
  column that does not stiffen as the stroke empties chamber 2.

Flow elements.  Any object with ``flow(dP, tau_y) -> Q`` and ``pressure_drop(Q, tau_y) -> dP``
(vectorised, odd, ``Q`` increasing in ``dP``; ``tau_y`` the yield stress in Pa) can be used.
An element may also provide ``implicit_pressure_drop(a, b, tau_y)``, the root of
``y + a flow(y) = b`` (see :func:`solve_implicit`); otherwise a bracketed solver that only calls
``flow`` is used, so an MR-valve adapter around a Buckingham (Eq. 3-6) solver needs just the two
methods and an entry in :data:`FLOW_ELEMENTS`.

Integration (:class:`OleoStrut`).  The flow law makes the pressure difference stiff: with
``K = 1/C_1 + 1/C_2`` the relaxation rate is ``K dQ/d(dP)``, ~ 1e3 1/s at 10 MPa for the I-23
orifice and oil (beta = 1.7 GPa) and unbounded as ``dP -> 0`` (the square-root law has an
infinite slope there; a Bingham valve has a plug).  No explicit substep is stable near flow
reversal, so each of the ``n_sub`` substeps ``dt`` is linearly implicit (backward) Euler with
the compliances frozen at the start of the substep and the flow implicit::

    y+ + dt K Q(y+) = y + dt x' (a_2i / C_2 - (a_2o - a_2i) / C_1),     y = P_2 - P_1

a scalar monotone equation with its root between 0 and the right-hand side (closed form for the
orifice).  Then ``P_2+ = P_2 + dt (a_2i x' - Q+) / C_2``, and chamber 1 takes the inflow
``dV = dt (Q+ + (a_2o - a_2i) x')`` with the gas law kept exact (:func:`gas_step`:
``v_a(P_1) - v_a(P_1+) + (v_1 / beta) (P_1+ - P_1) = dV`` by Newton from the tangent step), so
the linear form conserves volume to round-off.  The scheme is L-stable and monotone (no
ringing at flow reversal) for any ``dt`` and ``beta``; the substeps only set the accuracy
(first order).  Over the step the stroke is ``x_k + x'_k (t - t_k)``; a displacement input
that differs from the stroke the strut predicted for the end of the previous step (e.g. from a
plant's integrator) compresses both chambers without time to flow (``dV_1 = (a_2o - a_2i) dx``,
``dP_2 = a_2i dx / C_2``), so the pressures stay consistent with the actual stroke.  The model
has no cavitation (``P_2`` may go negative in fast rebound), no friction and no fluid inertia,
like the thesis'.

Seal friction (Sec. 4.5.3, Fig. 4-12).  The force may carry a friction term that the pressures do not::

    F = F_s + F_f tanh(x' / v_f)                                          [N]

``F_f`` (``seal_friction``) is the Coulomb friction of the rod and piston-head seals, smoothed over
the velocity ``v_f`` (``friction_velocity``) so that it passes zero continuously; ``x'`` is the stroke
rate of the last step (the force stays a state).  The thesis measured it "fairly significant",
decreasing with velocity and higher at full compression, and models pressures to eliminate it (0, the
default, in every Ch. 3 and Ch. 4 model); a test machine's load cell sees it, its pressure transducers
do not.

Compiled step (:meth:`OleoStrut.kernel`, :meth:`OleoStrut.output_kernel`, :mod:`mr_core.kernels`).  The
numpy step at batch one costs milliseconds (with the MR valve, nested iterative solves of a few dozen numpy
calls per iteration); the kernel runs the same algorithm per batch element: the same substeps and laws (the
:func:`kernels.jitable <mr_core.kernels.jitable>` functions below, called by both paths), the same Illinois
iteration with its tolerance and limit, and for the MR valve a scalar twin (:func:`_valve_flow`) of
``AnnularValve.flow_rate`` (its Newton iteration, tolerance and plug; numba's cache sees edits to this file
only, so the twin lives here and ``test_strut_mr_valve.py`` checks it equals ``mr_valve`` bit for bit).  Two
differences of rounding remain: numpy stops an iteration when every element of the batch has converged, the
kernel when its own has (one more iteration moves a converged root by less than its tolerance, 1e-12
relative); and numpy's vectorised ``power`` (the gas law) can differ from the scalar one by an ulp.  Flow
elements other than the shipped orifice and MR valve have no kernel (``kernel`` returns ``None``; the engine
steps them with numpy).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from mr_core import kernels
from mr_core.block import Block, ParameterError, ParamSpec, column, resolve_params
from mr_damper_model import mr_valve
from mr_damper_model.mr_valve import AnnularValve

_STRUT = "thesis Sec. 3.3, Fig. 3-3, Table 3-1 (I-23)"


class FlowElement(Protocol):
    """A valve between chambers 2 and 1: ``Q`` (m^3/s, 2 -> 1) versus ``dP = P_2 - P_1`` (Pa)."""

    def flow(self, dP: Any, tau_y: Any) -> np.ndarray:
        """Volume flow for the pressure drop ``dP`` and yield stress ``tau_y`` (Pa); odd in dP."""

    def pressure_drop(self, Q: Any, tau_y: Any) -> np.ndarray:
        """Pressure drop (Pa) that drives the flow ``Q``; the inverse of :meth:`flow`."""


@dataclass(frozen=True)
class Orifice:
    """Sharp-edged orifice, Eq. 3-8: ``Q = C_d a_o sqrt(2 |dP| / rho) sign(dP)``; ``tau_y`` unused."""

    C_d: Any
    area: Any
    rho: Any

    @property
    def k(self) -> Any:
        """Flow coefficient ``C_d a_o sqrt(2 / rho)`` (m^3/s/Pa^0.5)."""
        return self.C_d * self.area * np.sqrt(2.0 / self.rho)

    def flow(self, dP: Any, tau_y: Any = 0.0) -> np.ndarray:
        return _orifice_flow(dP, self.k)

    def pressure_drop(self, Q: Any, tau_y: Any = 0.0) -> np.ndarray:
        return np.sign(Q) * (np.asarray(Q) / self.k) ** 2

    def implicit_pressure_drop(self, a: Any, b: Any, tau_y: Any = 0.0) -> np.ndarray:
        """Closed-form root of ``y + a k sign(y) sqrt|y| = b``: ``sqrt|y|`` solves a quadratic."""
        return _orifice_implicit(a, b, self.k)


@kernels.jitable
def _orifice_flow(dP, k):
    """Eq. 3-8 with the flow coefficient ``k`` (:attr:`Orifice.k`)."""
    return k * np.sign(dP) * np.sqrt(np.abs(dP))


@kernels.jitable
def _orifice_implicit(a, b, k):
    """:meth:`Orifice.implicit_pressure_drop` with the flow coefficient ``k``."""
    ak, bb = a * k, np.abs(b)
    u = 2.0 * bb / (ak + np.sqrt(ak * ak + 4.0 * bb))
    return np.sign(b) * u * u


#: Relative tolerance (on ``|b|``, plus 1e-9 Pa) and iteration limit of :func:`solve_implicit`'s Illinois method.
_RTOL, _MAXITER, _ATOL = 1e-12, 200, 1e-9


def solve_implicit(element: FlowElement, a: Any, b: Any, tau_y: Any, rtol: float = _RTOL,
                   maxiter: int = _MAXITER) -> np.ndarray:
    """The pressure drop ``y`` (Pa) with ``y + a flow(y, tau_y) = b`` (``a`` > 0 in Pa s/m^3, ``b`` in Pa).

    Uses ``element.implicit_pressure_drop`` when it exists; otherwise the Illinois (modified
    regula falsi) method on the bracket ``[0, |b|]`` (the flow has the sign of ``y``), which
    needs only ``flow`` and is robust to plugs (zero flow below a yield pressure).
    """
    direct = getattr(element, "implicit_pressure_drop", None)
    if direct is not None:
        return direct(a, b, tau_y)
    a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    bb = np.abs(b)
    lo, hi = np.zeros_like(bb), bb.copy()
    g_lo, g_hi = -bb, a * element.flow(bb, tau_y)
    side = np.zeros(bb.shape, dtype=int)
    tol = rtol * bb + _ATOL
    u = hi.copy()
    for _ in range(maxiter):
        u = _false_position(lo, hi, g_lo, g_hi)
        g_u = u + a * element.flow(u, tau_y) - bb
        if np.all(np.abs(g_u) <= tol):
            break
        lo, hi, g_lo, g_hi, side = _illinois_bracket(u, g_u, lo, hi, g_lo, g_hi, side)
    return np.sign(b) * u


@kernels.jitable
def _false_position(lo, hi, g_lo, g_hi):
    """The secant point of the bracket ``[lo, hi]`` (its upper end where the residuals do not differ)."""
    span = g_hi - g_lo
    return kernels.where(span > 0.0, hi - g_hi * (hi - lo) / kernels.where(span > 0.0, span, 1.0), hi)


@kernels.jitable
def _illinois_bracket(u, g_u, lo, hi, g_lo, g_hi, side):
    """The bracket after the point ``u`` of residual ``g_u``: ``(lo, hi, g_lo, g_hi, side)``, the residual kept
    at the end that stays on the same side twice running halved (the Illinois modification)."""
    up = g_u > 0.0
    g_lo = kernels.where(np.logical_and(up, side == 1), 0.5 * g_lo, g_lo)
    g_hi = kernels.where(np.logical_and(np.logical_not(up), side == -1), 0.5 * g_hi, g_hi)
    hi, g_hi = kernels.where(up, u, hi), kernels.where(up, g_u, g_hi)
    lo, g_lo = kernels.where(up, lo, u), kernels.where(up, g_lo, g_u)
    return lo, hi, g_lo, g_hi, kernels.where(up, 1, -1)


def _orifice(p: Mapping) -> Orifice:
    area = 0.25 * np.pi * np.asarray(p["d_o"]) ** 2
    if np.any(area >= np.asarray(p["a_2i"])):
        raise ParameterError("oleo_strut: the orifice area pi d_o^2 / 4 must be smaller than the piston area a_2i")
    return Orifice(C_d=p["C_d"], area=area, rho=p["rho"])


class MRValveElement:
    """The flow-mode MR valve as a flow element: Buckingham flow in the active length, Newtonian in the
    inactive one (``mr_valve.AnnularValve``, Eqs. 3-6/3-7); it plugs below the yield pressure."""

    def __init__(self, valve: AnnularValve) -> None:
        self.valve = valve
        constants = _valve_constants(valve)
        self._scalar = tuple(map(float, constants)) if all(np.ndim(c) == 0 for c in constants) else None

    def flow(self, dP, tau_y):
        """``Q(dP, tau_y)`` (m^3/s) of ``AnnularValve.flow_rate``.  A scalar drop and yield stress of a single valve
        (the monolithic reference's right-hand side, :func:`strut_rhs`) take the kernels' scalar twin of the law,
        :func:`_valve_flow`, in Python: the same value bit for bit (test_strut_mr_valve.py) in a tenth of the time
        of numpy on one element."""
        if self._scalar is None or np.ndim(dP) or np.ndim(tau_y):
            return self.valve.flow_rate(dP, tau_y)
        tau = float(tau_y)
        if not (tau >= 0.0 and np.isfinite(tau)):
            mr_valve._yield_stress(tau)                     # raises its error
        return _valve_flow(float(dP), tau, *self._scalar, mr_valve._STEP_TOL, mr_valve._MAX_ITER)

    def pressure_drop(self, Q, tau_y):
        return self.valve.pressure_drop(Q, tau_y)


def _mr_valve(p: Mapping) -> MRValveElement:
    return MRValveElement(AnnularValve(gap=p["valve_gap"], mean_diameter=p["valve_mean_diameter"],
                                       active_length=p["valve_active_length"],
                                       inactive_length=p["valve_inactive_length"], viscosity=p["viscosity"]))


#: Flow elements by the name of the ``flow_element`` parameter: factories of validated params.
FLOW_ELEMENTS: dict[str, Callable[[Mapping], FlowElement]] = {"orifice": _orifice, "mr_valve": _mr_valve}


@dataclass(frozen=True)
class StrutModel:
    """Geometry, gas and fluid of one strut (arrays of shape ``(n,)`` or floats) and its valve."""

    P_a0: Any
    v_a0: Any
    v_10: Any
    v_20: Any
    a_2i: Any
    a_2o: Any
    m: Any
    beta: Any
    linear: bool
    element: FlowElement


def strut_model(params: Mapping[str, Any] | None = None, n: int | None = None) -> StrutModel:
    """Validate :class:`OleoStrut` parameters and build the model (columns of length ``n`` if given)."""
    p = resolve_params(OleoStrut.PARAMS, params, OleoStrut.NAME)
    if n is not None:
        p = {k: column(v, n) if isinstance(v, (float, np.ndarray)) else v for k, v in p.items()}
    geo = {k: p[k] for k in ("P_a0", "v_a0", "v_10", "v_20", "a_2i", "a_2o", "m", "beta")}
    return StrutModel(**geo, linear=p["compressibility"] == "linear", element=FLOW_ELEMENTS[p["flow_element"]](p))


def gas_volume(p1: Any, model: StrutModel) -> np.ndarray:
    """Eq. 3-2 inverted: ``v_a = v_a0 (P_a0 / P_1)^(1/m)`` (m^3)."""
    return _gas_volume(p1, model.P_a0, model.v_a0, model.m)


def fluid_compliances(p1: Any, stroke: Any, model: StrutModel) -> tuple[np.ndarray, np.ndarray]:
    """Fluid compliances ``v_1 / beta`` and ``v_2 / beta`` (m^3/Pa) at ``P_1`` and stroke ``x``."""
    return _fluid_compliances(p1, stroke, model.linear, model.P_a0, model.v_a0, model.v_10, model.v_20, model.a_2i,
                              model.a_2o, model.m, model.beta)


@kernels.jitable
def _gas_volume(p1, P_a0, v_a0, m):
    """:func:`gas_volume` of the gas data."""
    return v_a0 * (P_a0 / p1) ** (1.0 / m)


@kernels.jitable
def _gas_compliance(p1, f1, P_a0, v_a0, m):
    """``C_1 = v_a / (m P_1) + v_1 / beta`` (m^3/Pa), ``f1 = v_1 / beta``."""
    return _gas_volume(p1, P_a0, v_a0, m) / (m * p1) + f1


@kernels.jitable
def _fluid_compliances(p1, stroke, linear, P_a0, v_a0, v_10, v_20, a_2i, a_2o, m, beta):
    """:func:`fluid_compliances` of the strut data (``linear``: the ``"linear"`` compressibility)."""
    if linear:
        return v_10 / beta, v_20 / beta
    v_1 = v_10 + v_a0 - (a_2o - a_2i) * stroke - _gas_volume(p1, P_a0, v_a0, m)
    return v_1 / beta, (v_20 - a_2i * stroke) / beta


def strut_rhs(state: Any, stroke: Any, stroke_rate: Any, tau_y: Any, params: StrutModel) -> np.ndarray:
    """``d(P_1, P_2)/dt`` (Pa/s) for ``state = (P_1, P_2)`` (Pa), stroke ``x`` (m) and rate ``x'`` (m/s).

    ``params`` is a :class:`StrutModel` (:func:`strut_model`); vectorised over the last axis.
    """
    p1, p2 = state
    f1, c2 = fluid_compliances(p1, stroke, params)
    c1 = gas_volume(p1, params) / (params.m * p1) + f1
    q = params.element.flow(p2 - p1, tau_y)
    return np.stack([(q + (params.a_2o - params.a_2i) * stroke_rate) / c1, (params.a_2i * stroke_rate - q) / c2])


def gas_step(p1: Any, dvol: Any, f1: Any, model: StrutModel, iterations: int = 2) -> np.ndarray:
    """Chamber 1 after the inflow ``dvol`` (m^3): the ``P_1'`` with ``v_a(P_1) - v_a(P_1') + f1 (P_1' - P_1) = dvol``.

    The gas law is kept exact (Newton from the tangent step); ``f1 = v_1 / beta`` is held.
    """
    return _gas_step(p1, dvol, f1, model.P_a0, model.v_a0, model.m, iterations)


@kernels.jitable
def _gas_step(p1, dvol, f1, P_a0, v_a0, m, iterations):
    """:func:`gas_step` of the gas data."""
    va = _gas_volume(p1, P_a0, v_a0, m)
    p = p1 + dvol / (va / (m * p1) + f1)
    for _ in range(iterations):
        vp = _gas_volume(p, P_a0, v_a0, m)
        p = p - (va - vp + f1 * (p - p1) - dvol) / (vp / (m * p) + f1)
    return p


def strut_force(state: Any, params: StrutModel) -> np.ndarray:
    """Eq. 3-1: ``F_s = (P_2 - P_1) a_2i + P_1 a_2o`` (N, compression positive)."""
    p1, p2 = state
    return _strut_force(p1, p2, params.a_2i, params.a_2o)


@kernels.jitable
def _strut_force(p1, p2, a_2i, a_2o):
    """Eq. 3-1 of the chamber pressures."""
    return (p2 - p1) * a_2i + p1 * a_2o


@kernels.jitable
def _stroke_jump(p1, p2, dx, f1, c2, P_a0, v_a0, m, a1, a2, iterations):
    """Chambers after a stroke ``dx`` with no time to flow: ``dV_1 = a1 dx`` into chamber 1, ``dP_2 = a2 dx / C_2``."""
    return _gas_step(p1, a1 * dx, f1, P_a0, v_a0, m, iterations), p2 + a2 * dx / c2


@kernels.jitable
def _implicit_coefficients(p1, p2, f1, c2, v, dt, P_a0, v_a0, m, a1, a2):
    """``(a, b)`` of the substep's implicit equation ``y + a Q(y) = b``: ``a = dt (1 / C_1 + 1 / C_2)``,
    ``b = P_2 - P_1 + dt x' (a2 / C_2 - a1 / C_1)``."""
    c1 = _gas_compliance(p1, f1, P_a0, v_a0, m)
    return dt * (1.0 / c1 + 1.0 / c2), p2 - p1 + dt * v * (a2 / c2 - a1 / c1)


@kernels.jitable
def _chambers_after(p1, p2, q, f1, c2, v, dt, P_a0, v_a0, m, a1, a2, iterations):
    """Chambers at the end of the substep with the flow ``q``: chamber 1 takes ``dt (q + a1 x')`` (exact gas law),
    ``P_2 += dt (a2 x' - q) / C_2``."""
    return _gas_step(p1, dt * (q + a1 * v), f1, P_a0, v_a0, m, iterations), p2 + dt * (a2 * v - q) / c2


@kernels.jitable
def _seal_friction(v, F_f, v_f):
    """Seal friction ``F_f tanh(x' / v_f)`` (N, with the stroke rate: it resists the motion)."""
    return F_f * np.tanh(v / v_f)


def _area(d_mm: float) -> float:
    return 0.25 * np.pi * (d_mm * 1e-3) ** 2


class OleoStrut(Block):
    """Oleo-pneumatic shock strut (thesis Sec. 3.3); see the module docstring.

    Inputs: ``landing/strut_displacement`` x (m) and ``landing/strut_velocity`` x' (m/s), both
    compression positive, and ``landing/yield_stress_cmd`` tau_y (Pa, for an MR valve; clipped
    at 0).  Outputs: ``landing/strut_force`` F_s (N, compression positive, with the seal friction)
    and the two pressures the Ch. 4 prototype measures, ``landing/pressure_fluid`` P_2 (the non-gas
    side of the piston) and ``landing/pressure_gas`` P_1 (absolute, Pa).  The stroke starts at
    full extension, x = 0, with both chambers at ``P_a0``, so ``F_s(t0) = P_a0 a_2o``.
    """

    NAME = "oleo_strut"
    INPUTS = ("landing/strut_displacement", "landing/strut_velocity", "landing/yield_stress_cmd")
    OUTPUTS = ("landing/strut_force", "landing/pressure_fluid", "landing/pressure_gas")
    #: Direct-feedthrough on no input of the same instant (DESIGN 4): the force at t_k is that of the chamber
    #: pressures at t_k, a state (the friction that of the last step's rate); a stroke the strut did not predict
    #: compresses the chambers at the start of the step (:meth:`_at`), as in
    #: :class:`mr_damper_model.dynamic_damper.MRDamper`.
    FEEDTHROUGH = OUTPUTS
    DEPENDS = {name: () for name in OUTPUTS}
    PARAMS = (
        ParamSpec("flow_element", "orifice", "valve between the chambers: 'orifice' = Eq. 3-8 (passive strut, "
                  "Sec. 3.3.2), 'mr_valve' = the flow-mode MR valve (Sec. 3.3.1, Eqs. 3-6/3-7)",
                  kind="str", choices=tuple(FLOW_ELEMENTS), batchable=False),
        ParamSpec("compressibility", "full", "'full': v/beta with the current chamber volumes (Eqs. 3-4, 3-5); "
                  "'linear': v/beta fixed at the initial volumes, drift-free over many cycles (Sec. 3.3.1)",
                  kind="str", choices=("full", "linear"), batchable=False),
        ParamSpec("P_a0", 9.5e5, f"initial gas inflation pressure P_a0 at full extension ({_STRUT})", "Pa",
                  1.0e4, 1.0e8),
        ParamSpec("v_a0", 170e-6, f"initial gas volume v_a0 ({_STRUT})", "m^3", 1.0e-7, 1.0),
        ParamSpec("v_10", 201e-6, f"initial fluid volume of chamber 1, mixed with the gas ({_STRUT})", "m^3",
                  1.0e-8, 1.0),
        ParamSpec("v_20", 132e-6, f"initial fluid volume of chamber 2, swept by a_2i ({_STRUT})", "m^3",
                  1.0e-8, 1.0),
        ParamSpec("a_2i", 10.18e-4, f"inner area of the cylinder sealing on the piston head: the damping area "
                  f"({_STRUT})", "m^2", 1.0e-6, 1.0),
        ParamSpec("a_2o", 13.85e-4, f"outer area of that cylinder: the gas (reference) area ({_STRUT})", "m^2",
                  1.0e-6, 1.0),
        ParamSpec("m", 1.1, "polytropic gas exponent m (Eq. 3-2): 1.1 for mixed fluid and gas (Sec. 3.6.1), "
                  "1.33 identified for the MR prototype (Sec. 4.5.2)", "", 1.0, 1.67),
        ParamSpec("beta", 1.7e9, "fluid bulk modulus beta: 1.7 GPa for hydraulic oil (Sec. 3.6.1), 0.3 GPa "
                  "identified for the aerated MR fluid (Sec. 4.5.1)", "Pa", 1.0e7, 1.0e10),
        ParamSpec("rho", 872.6, "fluid density rho (Eq. 3-8): Aeroshell 41 oil 872.6 (Sec. 3.3.2), AD57 MR "
                  "fluid 3290 (Table 3-2)", "kg/m^3", 100.0, 2.0e4),
        ParamSpec("C_d", 0.52, "orifice discharge coefficient C_d (Eq. 3-8): 0.52 fits the I-23 drop test "
                  "(Sec. 3.6.1, Fig. 3-10); 0.6 nominal", "", 0.05, 1.0),
        ParamSpec("d_o", 4.8e-3, f"orifice diameter d_p, area a_o = pi d_o^2 / 4 ({_STRUT})", "m", 1.0e-4, 0.5),
        ParamSpec("valve_gap", 0.59e-3, "MR valve annular gap h (Table 3-3)", "m", 1.0e-5, 0.01),
        ParamSpec("valve_mean_diameter", 30.73e-3, "MR valve mean annulus diameter d (Table 3-3)", "m", 1.0e-3, 1.0),
        ParamSpec("valve_active_length", 26.63e-3, "MR valve active (field) length, all stages (Table 3-3: "
                  "3 stages x l_a, l_a = 2 t_b = t_a by Eq. 3-19)", "m", 0.0, 1.0),
        ParamSpec("valve_inactive_length", 18.37e-3, "MR valve inactive length (Table 3-3: l_t - active)", "m",
                  0.0, 1.0),
        ParamSpec("viscosity", 0.1, "MR fluid plastic viscosity: AD57 0.1 Pa s (Table 3-2), 0.14 identified (Ch. 4)",
                  "Pa s", 1.0e-4, 10.0),
        ParamSpec("seal_friction", 0.0, "Coulomb seal friction F_f in the force, not in the pressures (Sec. 4.5.3, "
                  "Fig. 4-12; 0 in the thesis' models)", "N", 0.0, 1.0e5),
        ParamSpec("friction_velocity", 5e-3, "velocity v_f over which the seal friction F_f tanh(x'/v_f) changes sign",
                  "m/s", 1.0e-6, 1.0),
        ParamSpec("n_sub", 10, "linearly implicit Euler substeps per exchange step", "", 1, 10000, kind="int",
                  batchable=False),
    )

    def _reset(self, params: dict, n: int) -> dict:
        self._model = strut_model(params, n)
        self._p1 = np.array(column(params["P_a0"], n), dtype=float)   # own arrays: steps update them in place
        self._p2 = self._p1.copy()
        self._x_end = np.zeros(n)       # stroke predicted for the end of the last step
        self._q = np.zeros(n)
        self._v = np.zeros(n)           # stroke rate of the last step (seal friction)
        self._friction = (column(params["seal_friction"], n), column(params["friction_velocity"], n))
        return self._outputs()

    def _outputs(self) -> dict:
        """Force (Eq. 3-1 and the seal friction) and the two pressures of the current state."""
        friction = _seal_friction(self._v, *self._friction)
        return {"landing/strut_force": strut_force((self._p1, self._p2), self._model) + friction,
                "landing/pressure_fluid": self._p2.copy(), "landing/pressure_gas": self._p1.copy()}

    @property
    def pressures(self) -> tuple[np.ndarray, np.ndarray]:
        """Chamber pressures ``(P_1, P_2)`` (Pa) at the end of the last step."""
        return self._p1.copy(), self._p2.copy()

    @property
    def flow_rate(self) -> np.ndarray:
        """Valve flow ``Q`` (m^3/s, chamber 2 -> 1) over the last substep."""
        return self._q.copy()

    def _at(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Chamber pressures with the stroke at ``x``: a stroke the strut did not predict (``x - x_end``) has no
        time to flow, it compresses the chambers."""
        mdl = self._model
        f1, c2 = fluid_compliances(self._p1, self._x_end, mdl)
        return _stroke_jump(self._p1, self._p2, x - self._x_end, f1, c2, mdl.P_a0, mdl.v_a0, mdl.m,
                            mdl.a_2o - mdl.a_2i, mdl.a_2i, _GAS_ITERATIONS)

    def output(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        """``F(t_k)`` (N) and ``P_2``, ``P_1`` (Pa): the force and pressures of the chambers at ``t_k``."""
        return self._outputs()

    def step(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        """Advance ``[t, t + h]`` with the stroke rate and yield stress held (no sampled outputs).

        The state arrays are updated in place (the kernels share them)."""
        if not h > 0.0:
            raise ValueError(f"{self.NAME}: step length h = {h!r} s must be > 0")
        mdl, n_sub = self._model, self.params["n_sub"]
        a1, a2 = mdl.a_2o - mdl.a_2i, mdl.a_2i
        gas = (mdl.P_a0, mdl.v_a0, mdl.m)
        x = np.asarray(inputs["landing/strut_displacement"], dtype=float)
        v = np.asarray(inputs["landing/strut_velocity"], dtype=float)
        tau = np.maximum(np.asarray(inputs["landing/yield_stress_cmd"], dtype=float), 0.0)
        p1, p2 = self._at(x)
        dt = h / n_sub
        for j in range(1, n_sub + 1):
            f1, c2 = fluid_compliances(p1, x + v * (j * dt), mdl)
            k, b = _implicit_coefficients(p1, p2, f1, c2, v, dt, *gas, a1, a2)
            y = solve_implicit(mdl.element, k, b, tau)
            q = mdl.element.flow(y, tau)
            p1, p2 = _chambers_after(p1, p2, q, f1, c2, v, dt, *gas, a1, a2, _GAS_ITERATIONS)
        self._p1[...], self._p2[...], self._q[...] = p1, p2, q
        self._x_end[...] = x + v * h
        self._v[...] = v
        return {}

    def output_kernel(self, h: float) -> kernels.Kernel | None:
        """The compiled output (:func:`_output_kernel`) on the arrays :meth:`kernel` updates, or ``None`` when the
        flow element has no kernel."""
        if self.kernel(h) is None:
            return None
        mdl = self._model
        data = np.array([np.broadcast_to(value, (self.n,)) for value in (mdl.a_2i, mdl.a_2o, *self._friction)])
        return kernels.Kernel(_output_kernel, (self._p1, self._p2, self._v, data))

    def kernel(self, h: float) -> kernels.Kernel | None:
        """The compiled step (:func:`_step_kernel`) over this strut's state, or ``None`` for a flow element other
        than the :class:`Orifice` and :class:`MRValveElement` (around an :class:`AnnularValve`) of
        :data:`FLOW_ELEMENTS`."""
        if not h > 0.0:
            raise ValueError(f"{self.NAME}: step length h = {h!r} s must be > 0")
        mdl, n = self._model, self.n
        element = mdl.element
        rows = np.zeros((len(_VALVE_ROWS), n))
        if type(element) is Orifice:
            kind = _ORIFICE
            rows[0] = element.k
        elif type(element) is MRValveElement and type(element.valve) is AnnularValve:
            kind = _MR_VALVE
            rows[:] = [np.broadcast_to(r, (n,)) for r in _valve_constants(element.valve)]
        else:
            return None
        for name in ("_p1", "_p2", "_x_end", "_q", "_v"):   # own, contiguous: the kernels update them in place
            value = getattr(self, name)
            if not (type(value) is np.ndarray and value.flags.c_contiguous and value.flags.writeable
                    and value.dtype == np.float64 and value.base is None):
                setattr(self, name, np.array(value, dtype=float))
        data = np.array([np.broadcast_to(value, (n,)) for value in (mdl.P_a0, mdl.v_a0, mdl.v_10, mdl.v_20, mdl.a_2i,
                                                                     mdl.a_2o, mdl.m, mdl.beta, mdl.a_2o - mdl.a_2i)])
        config = np.array([self.params["n_sub"], kind, mdl.linear, _GAS_ITERATIONS, _MAXITER, mr_valve._MAX_ITER])
        tolerances = np.array([_RTOL, _ATOL, mr_valve._STEP_TOL])
        state = (self._p1, self._p2, self._x_end, self._q, self._v, data, rows, config, tolerances)
        return kernels.Kernel(_step_kernel, state)


#: Newton iterations of the gas law per chamber-1 update (:func:`gas_step`'s default).
_GAS_ITERATIONS = 2
#: Flow elements the kernel knows (``config[1]``) and its rows of element data: the orifice's flow coefficient
#: in row 0; the MR valve's ``l_a``, ``h``, ``l_i / l_a``, ``b = pi d``, ``h^3``, ``12 mu l_a``.
_ORIFICE, _MR_VALVE = 0, 1
_VALVE_ROWS = ("l_a", "h", "ratio", "b", "h3", "r")


def _valve_constants(valve: AnnularValve) -> tuple:
    """The valve data of :func:`_valve_flow` (the rows :data:`_VALVE_ROWS`): ``l_a``, ``h`` (m), ``l_i / l_a``,
    ``b = pi d`` (m), ``h^3`` (m^3), ``12 mu l_a`` (Pa s m); scalars or ``(n,)`` arrays as the valve's fields."""
    return (valve.active_length, valve.gap, valve.inactive_length / valve.active_length, valve.circumference,
            valve.gap ** 3, 12.0 * valve.viscosity * valve.active_length)


@kernels.jitable
def _valve_flow(dp, tau, l_a, gap, ratio, b, h3, r, step_tol, maxiter):
    """``AnnularValve.flow_rate(dp, tau)`` for one valve (its scalar twin, :mod:`mr_damper_model.mr_valve`):
    zero below the yield pressure ``2 a``, ``a = l_a tau / h``; else the active drop ``P`` by the monotone
    Newton iteration of ``P + (l_i / l_a) phi(P) = |dp|`` and the Buckingham flow of ``P``."""
    a = l_a * tau / gap
    target = np.maximum(np.abs(dp), 2.0 * a)     # plugged elements sit at P = 2a, Q = 0
    p, converged = target, False
    for _ in range(maxiter):
        u = 2.0 * a / p if p > 0.0 else 0.0
        s = 1.0 - u
        f = p + ratio * p * s * s * (1.0 + 0.5 * u) - target
        step = f / (1.0 + ratio * s * (1.0 + u + u * u))
        p = np.maximum(p - step, 2.0 * a)
        if np.abs(step) <= step_tol * p:
            converged = True
            break
    if not converged:
        raise RuntimeError("valve inverse: Newton iteration did not converge")
    pa = np.abs(p)                                # buckingham_flow_rate(P)
    sheared = np.maximum(pa - 2.0 * a, 0.0)
    phi = sheared * sheared * (pa + a) / (pa * pa) if pa > 0.0 else 0.0
    return np.sign(dp) * (np.sign(p) * phi * b * h3 / r)


@kernels.jitable
def _valve_implicit(a, rhs, tau, l_a, gap, ratio, b, h3, r, tolerances, config):
    """:func:`solve_implicit` (Illinois method) for one MR valve."""
    bb = np.abs(rhs)
    lo, hi = 0.0, bb
    g_lo, g_hi = -bb, a * _valve_flow(bb, tau, l_a, gap, ratio, b, h3, r, tolerances[2], config[5])
    side = 0
    tol = tolerances[0] * bb + tolerances[1]
    u = hi
    for _ in range(config[4]):
        u = _false_position(lo, hi, g_lo, g_hi)
        g_u = u + a * _valve_flow(u, tau, l_a, gap, ratio, b, h3, r, tolerances[2], config[5]) - bb
        if np.abs(g_u) <= tol:
            break
        lo, hi, g_lo, g_hi, side = _illinois_bracket(u, g_u, lo, hi, g_lo, g_hi, side)
    return np.sign(rhs) * u


@kernels.kernel
def _step_kernel(state, inputs, outputs, h):
    """:meth:`OleoStrut.step` per batch element, with the same functions (compiled by numba)."""
    p1s, p2s, x_end, qs, vs_end, data, rows, config, tolerances = state
    xs, vs, taus = inputs
    n_sub, kind, linear, gas_iter = config[0], config[1], config[2] != 0, config[3]
    dt = h / n_sub
    for i in range(p1s.size):
        P_a0, v_a0, v_10, v_20, a_2i, a_2o, m, beta = (data[0, i], data[1, i], data[2, i], data[3, i], data[4, i],
                                                       data[5, i], data[6, i], data[7, i])
        a1, a2 = data[8, i], a_2i
        x, v, tau = xs[i], vs[i], np.maximum(taus[i], 0.0)
        if kind == _MR_VALVE and not np.isfinite(tau):
            raise ValueError("the yield stress tau_y must be finite and >= 0 Pa")
        p1, p2 = p1s[i], p2s[i]
        f1, c2 = _fluid_compliances(p1, x_end[i], linear, P_a0, v_a0, v_10, v_20, a_2i, a_2o, m, beta)
        p1, p2 = _stroke_jump(p1, p2, x - x_end[i], f1, c2, P_a0, v_a0, m, a1, a2, gas_iter)
        q = 0.0
        for j in range(1, n_sub + 1):
            f1, c2 = _fluid_compliances(p1, x + v * (j * dt), linear, P_a0, v_a0, v_10, v_20, a_2i, a_2o, m, beta)
            k, b = _implicit_coefficients(p1, p2, f1, c2, v, dt, P_a0, v_a0, m, a1, a2)
            if kind == _ORIFICE:
                y = _orifice_implicit(k, b, rows[0, i])
                q = _orifice_flow(y, rows[0, i])
            else:
                y = _valve_implicit(k, b, tau, rows[0, i], rows[1, i], rows[2, i], rows[3, i], rows[4, i],
                                    rows[5, i], tolerances, config)
                q = _valve_flow(y, tau, rows[0, i], rows[1, i], rows[2, i], rows[3, i], rows[4, i], rows[5, i],
                                tolerances[2], config[5])
            p1, p2 = _chambers_after(p1, p2, q, f1, c2, v, dt, P_a0, v_a0, m, a1, a2, gas_iter)
        p1s[i], p2s[i], qs[i] = p1, p2, q
        x_end[i] = x + v * h
        vs_end[i] = v


@kernels.kernel
def _output_kernel(state, inputs, outputs, h):
    """:meth:`OleoStrut.output` per batch element: Eq. 3-1 of the chamber pressures with the seal friction, and the
    pressures (compiled by numba)."""
    p1s, p2s, vs, data = state
    force, fluid, gas = outputs
    for i in range(force.size):
        force[i] = _strut_force(p1s[i], p2s[i], data[0, i], data[1, i]) + _seal_friction(vs[i], data[2, i], data[3, i])
        fluid[i], gas[i] = p2s[i], p1s[i]


#: Parameter sets of :class:`OleoStrut`.  Values not printed in the thesis are marked "assumed".
STRUT_PRESETS: dict[str, dict[str, Any]] = {
    # I-23 nose gear, Table 3-1: passive strut, Aeroshell 41 oil, C_d = 0.52 (Sec. 3.6.1).
    "i23": dict(flow_element="orifice", P_a0=9.5e5, v_a0=170e-6, v_10=201e-6, v_20=132e-6, a_2i=10.18e-4,
                a_2o=13.85e-4, m=1.1, beta=1.7e9, rho=872.6, C_d=0.52, d_o=4.8e-3),
    # Chapter 4 MR prototype (RALLYE strut retrofit, Sec. 4.1/4.5): P_a0 = 7.5 bar, v_a0 = 66 cm^3
    # (Sec. 4.5.2), m = 1.33, beta = 0.3 GPa, AD57 (3290 kg/m^3); 173 ml of fluid (Sec. 4.1).
    # Assumed: a_2i = the 28 mm valve bore of Table 4-1, a_2o = a 32 mm cylinder, the 173 ml split
    # as 93 + 80 ml.  Its valve is the MR valve of Table 4-1 (MR_VALVE_PRESETS["ch4_prototype"]).
    "ch4_prototype": dict(P_a0=7.5e5, v_a0=66e-6, v_10=93e-6, v_20=80e-6, a_2i=_area(28.0), a_2o=_area(32.0),
                          m=1.33, beta=0.3e9, rho=3290.0,
                          # its MR valve, Table 4-1: one stage, l = 14 mm, h = 0.6 mm, t_a = 5.79 mm, t_b = 2.89 mm:
                          # active l_a = 2 t_b = t_a (Eq. 3-19), inactive l - l_a; d = 20.42 mm; identified
                          # viscosity 0.14 Pa s (Sec. 4.4)
                          flow_element="mr_valve", valve_gap=0.6e-3, valve_mean_diameter=20.42e-3,
                          valve_active_length=5.79e-3, valve_inactive_length=8.21e-3, viscosity=0.14),
    # Large-scale telescopic gear, Table 3-4: a_2o = the reference (rod) area a_1o, a_2i = the piston
    # head.  Assumed: v_10 = 1 l, v_20 = a_2i x 0.45 m, and an orifice of 17.1 mm, C_d = 0.6, that
    # passes the [dP_max, Q_max] = [19.3 MPa, 0.0291 m^3/s] of Table 3-5 in oil (no passive LST model
    # in the thesis, Sec. 3.7.1).
    "lst": dict(flow_element="orifice", P_a0=19e5, v_a0=3494e-6, v_10=1000e-6, v_20=96.77e-4 * 0.45,
                a_2i=96.77e-4, a_2o=77.24e-4, m=1.2, beta=1.7e9, rho=872.6, C_d=0.6, d_o=17.1e-3),
}

#: MR valve data for the ``mr_valve`` flow element (Buckingham valve, Eq. 3-6): SI units.
MR_VALVE_PRESETS: dict[str, dict[str, float]] = {
    # Optimised 3-stage I-23 valve, Table 3-3, with AD57 (Table 3-2).
    "i23": dict(l_t=45e-3, D_p=36e-3, n_stages=3, h=0.59e-3, t_a=8.88e-3, t_b=4.44e-3, d=30.72e-3, N=132,
                mu=0.1, tau_y_max=55e3, rho=3290.0),
    # Chapter 4 prototype valve, Table 4-1; identified viscosity 0.14 Pa s and 43 kPa at 1 A (Sec. 4.4), the field
    # lag tau of Eq. 4-2, 1.8 ms (Sec. 4.5.4): the defaults of mr_damper_model.valve_field.ValveField.  The thesis'
    # first guesses (0.1 Pa s, 16 kPa, 1.7 GPa, 60 cm^3, m 1.1, no lag) are strut_identify_tool.INITIAL_MODEL.
    "ch4_prototype": dict(l=14e-3, h=0.6e-3, t_a=5.79e-3, t_b=2.89e-3, d=20.42e-3, D_p=28e-3, N=136,
                          mu=0.14, tau_y_1A=43e3, tau=1.8e-3, rho=3290.0),
}
