"""Magnetic-circuit sizing of a stacked flow-mode MR valve (thesis Sec. 3.5, Eqs. 3-14 to 3-27; Sec. 3.6.3).

Geometry (Sec. 3.5.1, Fig. 3-1(b)).  The packaging fixes the valve diameter ``D_p`` and the
total stack length ``l_t``; the stack holds ``n`` identical stages of length ``l = l_t / n``
(Eq. 3-22, Fig. 3-6).  Each stage is a steel bobbin (core radius ``t_a``, a flange of height
``t_b`` at each end) carrying a coil of ``wraps`` layers of 24-gauge wire (diameter
``d_w`` = 0.516 mm, coil width ``w_c = wraps d_w``), an annular gap ``h`` and a flux return out to
``D_p / 2``.  The three critical steel areas are made equal::

    A_1 = pi t_a^2,   A_2 = pi (D_p^2 / 4 - (t_a + w_c + h)^2),   A_3 = 2 pi t_a t_b   (Eqs. 3-14..3-16)
    t_a = (-(w_c + h) + sqrt(D_p^2 / 2 - (w_c + h)^2)) / 2     (A_1 = A_2, Eq. 3-17)
    t_b = t_a / 2                                             (A_1 = A_3, Eq. 3-18)
    l_a = 2 t_b = t_a,   delta = l_a / l,   h_c = l - l_a     (per stage, Eqs. 3-19..3-21)
    N   = wraps floor(h_c / d_w)                              (turns per stage, Sec. 3.5.1)
    d   = 2 (t_a + w_c) + h                                   (mean diameter of the gap)

A stage is feasible when it holds at least one row of turns (``h_c >= d_w``).  The valve's
active length is ``n l_a`` and its inactive length ``n h_c`` (:class:`~mr_damper_model.mr_valve.AnnularValve`).

Performance at the maximum yield stress (Sec. 3.5.2).  With the fluid's design point
(``B_f``, ``H_f``) at ``tau_y_max`` (:class:`~mr_damper_model.fluids.MRFluid`)::

    phi = B_f A_f,  A_f = pi d t_b                            (flux through one pole, Eq. 3-23)
    B_s = phi / A_1                                           (flux density in the steel, Eq. 3-24)
    I   = (H_s(B_s) L_s + 2 H_f h) / N                        (Kirchhoff, Eq. 3-25)
    p   = n I^2 R_c,   R_c = sigma l_c / A_c                  (Eq. 3-26, sigma = 1.72e-8 Ohm m)
    tau = N phi / (I R_c)                                     (L/R time constant, Eq. 3-27)

``H_s`` is read from the 1018 steel curve (:func:`~mr_damper_model.fluids.steel_field_strength`).
``L_s`` is "the distance around the centre of each steel section" (Sec. 3.5.2): axially
``l - t_b`` (between the flange mid-planes) in the core and in the return, radially from the
core's mid-radius ``t_a / 2`` through each flange to the gap (``t_a / 2 + w_c``) and on to the
return's mid-radius (``(D_p / 2 - t_a - w_c - h) / 2``)::

    L_s = 2 (l - t_b) + 2 (t_a / 2 + w_c) + (D_p / 2 - t_a - w_c - h)

The wire length of a stage sums the circumference of each turn, ``l_c = 2 pi N (t_a + w_c / 2)``
(layer k at radius ``t_a + (k + 1/2) d_w``), and ``A_c = pi d_w^2 / 4``.  ``p`` holds with the
stages in series or in parallel; so does ``tau`` (per stage).  The valve mass counts the steel
of the ``D_p x l_t`` envelope less the coils and the gap, plus the copper of the wire
(densities 7870 and 8960 kg/m^3); the thesis does not state how it estimated ``m_v``.

Design choice (Sec. 3.6.3, Fig. 3-13).  Over a sweep of wrap and stage numbers at a given gap,
keep the candidates that reach ``tau_y_max`` without saturating the steel (``B_s < 1.3 T``) and
with a current near the 2.5 A rating of the wire -- at most 5 % above it, ``I <= 2.625 A``
(the thesis accepts 2.6 A, "which could be sustained for short periods of time") -- and take
the one with the largest control ratio (Eq. 3-28) at ``(Q_max, tau_y_max)``.  The gap ``h`` is
then tuned, by bisection, so that ``dP(Q_max, tau_y_max) = dP_max`` and rounded to the nearest
0.01 mm, the resolution of the thesis' tables (which therefore print 12.3 MPa for a desired
12.2 MPa).  Because ``h`` slightly changes the magnetic performance, the choice is repeated at the
tuned gap until it no longer changes (:func:`optimise`); the thesis found this unnecessary, and
for its four designs the re-check confirms the first choice.

The 5 % margin is the one value that reproduces all four thesis choices, and only narrowly: at
the tuned gaps the chosen I-23 valve needs 2.617 A while the LSL's 14-wrap rival, which the
thesis rejects for 16 wraps, needs 2.636 A (test_valve_design.py prints the margins).  Without
the 0.01 mm rounding the I-23 gap would be 0.5922 mm and its current 2.6251 A, on the limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mr_core.block import ParameterError, ParamSpec
from mr_damper_model.fluids import STEEL_DENSITY, MRFluid, steel_field_strength
from mr_damper_model.mr_valve import AnnularValve

WIRE_DIAMETER = 0.516e-3
"""Diameter of 24-gauge copper wire (m, thesis Sec. 3.5.1)."""

WIRE_AREA = np.pi * WIRE_DIAMETER ** 2 / 4.0
"""Cross-sectional area A_c of the wire (m^2)."""

COPPER_RESISTIVITY = 1.72e-8
"""Resistivity sigma of copper (Ohm m, thesis Sec. 3.5.2)."""

COPPER_DENSITY = 8960.0
"""Density of copper (kg/m^3)."""

B_SATURATION = 1.3
"""Flux density above which the steel is taken as saturated (T, thesis Sec. 3.5.2)."""

CURRENT_RATING = 2.5
"""Maximum operating current of 24-gauge wire (A, thesis Sec. 3.5.2, [123])."""

CURRENT_LIMIT = 1.05 * CURRENT_RATING
"""Accepted design current: the rating plus a 5 % short-time margin (A; Sec. 3.6.3 accepts 2.6 A)."""

GAP_STEP = 1.0e-5
"""Resolution to which the tuned gap is rounded (m): the 0.01 mm of thesis Tables 3-3 and 3-5."""

_BISECTIONS, _BRACKET_STEPS = 60, 40

_PACKAGING_SPECS = (
    ParamSpec("outer_diameter", 0.036, "constrained valve diameter D_p", "m", 1e-3, 2.0, batchable=False),
    ParamSpec("total_length", 0.045, "constrained length of the valve stack l_t", "m", 1e-3, 2.0, batchable=False),
)
_STAGE_SPECS = (
    ParamSpec("stages", 3, "number of stacked stages n", "", 1, 100, kind="int"),
    ParamSpec("wraps", 12, "number of coil wraps (layers)", "", 1, 1000, kind="int"),
    ParamSpec("gap", 0.59e-3, "annular valve gap h", "m", 1e-6, 0.05),
)


@dataclass(frozen=True)
class Packaging:
    """Packaging constraints of the valve: diameter ``D_p`` and stack length ``l_t`` (m)."""

    outer_diameter: float
    total_length: float

    def __post_init__(self) -> None:
        for spec in _PACKAGING_SPECS:
            object.__setattr__(self, spec.name, spec.check(getattr(self, spec.name), "Packaging"))


@dataclass(frozen=True)
class StageGeometry:
    """Geometry of ``n``-stage valves (Eqs. 3-14 to 3-22), arrays over a batch of candidates (m)."""

    packaging: Packaging
    stages: np.ndarray
    wraps: np.ndarray
    gap: np.ndarray
    coil_width: np.ndarray
    core_radius: np.ndarray
    stage_length: np.ndarray
    turns: np.ndarray

    @property
    def flange_height(self) -> np.ndarray:
        """Bobbin flange height t_b = t_a / 2 (Eq. 3-18)."""
        return 0.5 * self.core_radius

    @property
    def active_length(self) -> np.ndarray:
        """Active length of one stage, l_a = 2 t_b = t_a (Eq. 3-19)."""
        return self.core_radius

    @property
    def coil_height(self) -> np.ndarray:
        """Coil height h_c = l - l_a (Eq. 3-21)."""
        return self.stage_length - self.active_length

    @property
    def delta(self) -> np.ndarray:
        """Dimensionless valve length delta = l_a / l (Eq. 3-20)."""
        return self.active_length / self.stage_length

    @property
    def mean_diameter(self) -> np.ndarray:
        """Mean diameter d of the annular gap."""
        return 2.0 * (self.core_radius + self.coil_width) + self.gap

    @property
    def gap_inner_radius(self) -> np.ndarray:
        """Radius t_a + w_c of the flange rim, the inner wall of the gap."""
        return self.core_radius + self.coil_width

    @property
    def critical_areas(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A_1, A_2, A_3): core, flux return and flange areas (Eqs. 3-14 to 3-16), equal by design (m^2)."""
        outer = self.gap_inner_radius + self.gap
        return (np.pi * self.core_radius ** 2, np.pi * (0.25 * self.packaging.outer_diameter ** 2 - outer ** 2),
                2.0 * np.pi * self.core_radius * self.flange_height)

    @property
    def pole_area(self) -> np.ndarray:
        """Pole area of the fluid A_f = pi d t_b (Eq. 3-23)."""
        return np.pi * self.mean_diameter * self.flange_height

    @property
    def steel_path_length(self) -> np.ndarray:
        """Flux path length L_s in the steel of one stage (module docstring)."""
        return steel_path_length(self.stage_length, self.core_radius, self.flange_height, self.coil_width, self.gap,
                                 self.packaging.outer_diameter)

    @property
    def wire_length(self) -> np.ndarray:
        """Wire length l_c of one stage's coil (m)."""
        return 2.0 * np.pi * self.turns * (self.core_radius + 0.5 * self.coil_width)

    @property
    def feasible(self) -> np.ndarray:
        """True where the stage holds at least one row of turns."""
        return (self.core_radius > 0.0) & (self.turns >= 1)

    @property
    def valve_mass(self) -> np.ndarray:
        """Valve mass m_v (kg): envelope steel less coils and gap, plus the copper wire."""
        envelope = 0.25 * np.pi * self.packaging.outer_diameter ** 2 * self.packaging.total_length
        coil = np.pi * (self.gap_inner_radius ** 2 - self.core_radius ** 2) * self.coil_height
        gap = np.pi * self.mean_diameter * self.gap * self.packaging.total_length
        steel = envelope - self.stages * coil - gap
        return STEEL_DENSITY * steel + COPPER_DENSITY * self.stages * self.wire_length * WIRE_AREA

    def valve(self, viscosity: float) -> AnnularValve:
        """The annular valve of the whole stack: active n l_a, inactive n h_c."""
        return AnnularValve(gap=self.gap, mean_diameter=self.mean_diameter,
                            active_length=self.stages * self.active_length,
                            inactive_length=self.stages * self.coil_height, viscosity=viscosity)


def steel_path_length(length, core_radius, flange_height, coil_width, gap, outer_diameter):
    """``L_s = 2 (l - t_b) + 2 (t_a / 2 + w_c) + (D_p / 2 - t_a - w_c - h)`` (m), the module docstring's path."""
    return (2.0 * (length - flange_height) + 2.0 * (0.5 * core_radius + coil_width)
            + 0.5 * outer_diameter - core_radius - coil_width - gap)


def stage_geometry(packaging: Packaging, stages, wraps, gap) -> StageGeometry:
    """Geometry of the candidates (``stages``, ``wraps``, ``gap`` in m), broadcast as 1-D arrays or scalars."""
    n, w, h = np.broadcast_arrays(*(spec.check(value, "stage_geometry") for spec, value in
                                    zip(_STAGE_SPECS, (stages, wraps, gap))))
    coil_width = w * WIRE_DIAMETER
    wc_h = coil_width + h
    core_radius = 0.5 * (np.sqrt(np.maximum(0.5 * packaging.outer_diameter ** 2 - wc_h ** 2, 0.0)) - wc_h)
    stage_length = packaging.total_length / n
    rows = np.floor((stage_length - core_radius) / WIRE_DIAMETER + 1e-9)   # 1e-9: exact multiples stay whole
    return StageGeometry(packaging, n.astype(int), w.astype(int), h.astype(float), coil_width, core_radius,
                         stage_length, (np.maximum(rows, 0.0) * w).astype(int))


@dataclass(frozen=True)
class CircuitPerformance:
    """Magnetic and electric performance at tau_y_max (Eqs. 3-23 to 3-27), arrays over candidates."""

    flux: np.ndarray            # phi (Wb)
    b_steel: np.ndarray         # B_s (T)
    h_steel: np.ndarray         # H_s (A/m)
    current: np.ndarray         # I (A)
    resistance: np.ndarray      # R_c of one stage (Ohm)
    power: np.ndarray           # p of all stages (W)
    time_constant: np.ndarray   # tau (s)


def circuit_performance(geometry: StageGeometry, fluid: MRFluid, h_fluid: float | None = None) -> CircuitPerformance:
    """Flux, B_s, current, power and time constant to reach ``fluid.tau_y_max`` (Eqs. 3-23 to 3-27).

    ``h_fluid`` (A/m) overrides the datasheet field strength ``fluid.h_at_tau_max``, e.g. with
    Carlson's ``fluid.field_strength(fluid.b_at_tau_max)`` (thesis Sec. 4.4).
    """
    h_f = fluid.h_at_tau_max if h_fluid is None else h_fluid
    flux = fluid.b_at_tau_max * geometry.pole_area
    b_steel = flux / geometry.critical_areas[0]
    h_steel = steel_field_strength(b_steel)
    current = (h_steel * geometry.steel_path_length + 2.0 * h_f * geometry.gap) / geometry.turns
    resistance = COPPER_RESISTIVITY * geometry.wire_length / WIRE_AREA
    return CircuitPerformance(flux, b_steel, h_steel, current, resistance,
                              geometry.stages * current ** 2 * resistance,
                              geometry.turns * flux / (current * resistance))


@dataclass(frozen=True)
class Candidates:
    """Evaluated valve designs at (Q_max, tau_y_max): geometry, circuit and hydraulic performance."""

    geometry: StageGeometry
    circuit: CircuitPerformance
    valve: AnnularValve
    pressure_drop: np.ndarray     # dP at (Q_max, tau_y_max) (Pa)
    control_ratio: np.ndarray     # lambda (Eq. 3-28)
    reynolds: np.ndarray          # Re at Q_max (Eq. 3-29)

    @property
    def admissible(self) -> np.ndarray:
        """B_s < 1.3 T and I <= 2.625 A (Sec. 3.6.3)."""
        return (self.circuit.b_steel < B_SATURATION) & (self.circuit.current <= CURRENT_LIMIT)


def evaluate(packaging: Packaging, fluid: MRFluid, stages, wraps, gap, flow_rate: float) -> Candidates:
    """Evaluate feasible candidates at the flow rate ``flow_rate`` (m^3/s) and ``fluid.tau_y_max``."""
    geometry = stage_geometry(packaging, stages, wraps, gap)
    if not np.all(geometry.feasible):
        raise ParameterError("evaluate: some candidates have no room for a coil (h_c < wire diameter)")
    valve = geometry.valve(fluid.viscosity)
    dp = valve.pressure_drop(flow_rate, fluid.tau_y_max)
    return Candidates(geometry, circuit_performance(geometry, fluid), valve, dp,
                      dp / valve.pressure_drop(flow_rate, 0.0), valve.reynolds(flow_rate, fluid.density))


def sweep(packaging: Packaging, fluid: MRFluid, flow_rate: float, gap: float, stages, wraps) -> Candidates:
    """All feasible (stage, wrap) combinations of the sequences ``stages`` x ``wraps`` at ``gap`` (m)."""
    n, w = (grid.ravel() for grid in np.meshgrid(np.asarray(stages), np.asarray(wraps), indexing="ij"))
    ok = stage_geometry(packaging, n, w, gap).feasible
    if not np.any(ok):
        raise ParameterError("sweep: no stage/wrap combination fits the packaging")
    return evaluate(packaging, fluid, n[ok], w[ok], gap, flow_rate)


def choose(candidates: Candidates) -> int:
    """Index of the admissible candidate with the largest control ratio (Sec. 3.6.3)."""
    ok = candidates.admissible
    if not np.any(ok):
        raise ValueError(f"no candidate reaches tau_y_max with B_s < {B_SATURATION} T and I <= {CURRENT_LIMIT} A")
    return int(np.argmax(np.where(ok, candidates.control_ratio, -np.inf)))


def tune_gap(packaging: Packaging, fluid: MRFluid, stages: int, wraps: int, flow_rate: float, dp_max: float,
             gap: float, step: float = GAP_STEP) -> float:
    """Gap h (m) giving ``dP(flow_rate, tau_y_max) = dp_max`` (Pa), by bisection from ``gap``, rounded to ``step``.

    dP falls monotonically with h (as h^-1 to h^-3); ``step = 0`` returns the unrounded root.
    """
    def excess(h: float) -> float:
        valve = stage_geometry(packaging, stages, wraps, h).valve(fluid.viscosity)
        return float(valve.pressure_drop(flow_rate, fluid.tau_y_max)) - dp_max

    lo, hi = _bracket(excess, gap)
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess(mid) > 0.0 else (lo, mid)
    root = 0.5 * (lo + hi)
    return step * round(root / step) if step > 0.0 else root


def _bracket(excess, gap: float) -> tuple[float, float]:
    """Halve/double ``gap`` until ``excess(lo) >= 0 >= excess(hi)``."""
    lo, hi = gap, gap
    for _ in range(_BRACKET_STEPS):
        low_ok, high_ok = excess(lo) >= 0.0, excess(hi) <= 0.0
        if low_ok and high_ok:
            return lo, hi
        lo, hi = (lo if low_ok else 0.5 * lo), (hi if high_ok else 2.0 * hi)
    raise ValueError("tune_gap: no gap brackets the required pressure drop")


def optimise(packaging: Packaging, fluid: MRFluid, flow_rate: float, dp_max: float, gap: float, stages, wraps,
             step: float = GAP_STEP, max_passes: int = 10) -> Candidates:
    """Sec. 3.6.3: choose stages and wraps at ``gap``, tune the gap to ``dp_max``; repeat until settled.

    Returns the chosen design (scalar arrays) at its tuned gap.
    """
    chosen = None
    for _ in range(max_passes):
        candidates = sweep(packaging, fluid, flow_rate, gap, stages, wraps)
        i = choose(candidates)
        pick = (int(candidates.geometry.stages[i]), int(candidates.geometry.wraps[i]))
        if pick == chosen:
            return evaluate(packaging, fluid, *pick, gap, flow_rate)
        chosen = pick
        gap = tune_gap(packaging, fluid, *pick, flow_rate, dp_max, gap, step)
    raise RuntimeError(f"optimise: the design choice did not settle in {max_passes} passes")
