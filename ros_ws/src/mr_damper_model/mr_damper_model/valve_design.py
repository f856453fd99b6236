"""MR landing-gear valve designs of the thesis: presets, sizing and the Fig. 3-13 sweep (Sec. 3.6, 3.7).

Each preset is a packaging constraint (``D_p``, ``l_t``), an MR fluid and the valve requirement
``[dP_max, Q_max]`` at ``tau_y_max`` (Fig. 3-2, steps A-E); :func:`size_valve` runs the magnetic
optimisation of :func:`mr_damper_model.magnetic_circuit.optimise` (steps F-I) and reports the
quantities of Tables 3-3 and 3-5; :func:`mr_damper_model.valve_design_plots.plot_design_sweep`
draws the Fig. 3-13 sweep (a separate module, so that importing the designs never loads matplotlib).

* ``i23``: the Polish Institute of Aviation's I-23 nose gear with AD57 (Sec. 3.6, Table 3-1):
  D_p = 36 mm, l_t = 45 mm, Q_max = 2e-3 m^3/s, dP_max = 12.2 MPa (Sec. 3.6.2).  The sweep starts
  at the preliminary gap h = 0.57 mm of Sec. 3.6.2 (whose preliminary valve, with the erratum
  d = 30 mm instead of the printed 10 mm, indeed gives 12.2 MPa: test_mr_valve.py).  The fluid
  volume is v_10 + v_20 = 333 cm^3 (Table 3-1).
* ``lst-ad57``, ``lst-ad275``: the large-scale telescopic gear (Sec. 3.7.1, Table 3-4, Fig. 3-19):
  D_p = 111 mm (a_2i = 96.77 cm^2), l_t = 100 mm, Q_max = 0.0291 m^3/s and dP_max = 19.3 MPa
  (Table 3-5).  The thesis does not give the strut's fluid volume; 6.2 litres is back-calculated
  from Table 3-5's extra fluid mass with AD57 (15 kg / (3290 - 872.6) kg/m^3), and it then gives
  AD275's 16.7 kg independently.  Table 3-5 has two stages for both fluids (delta = 0.72 needs
  l = 50 mm); the text's "single valve stage" for AD57, and its 56 W for AD275 (Table: 65 W),
  are slips of the text.
* ``lsl-ad275``: the large-scale levered gear with AD275 (Sec. 3.7.2, Fig. 3-24): D_p = 133 mm,
  l_t = 50 mm, dP_max = 21.6 MPa.  Table 3-5 leaves Q_max blank; the text gives V_max = 1.26 m/s
  and F_h,max = 300 kN <-> 21.6 MPa, i.e. a piston area 300 kN / 21.6 MPa = pi (133 mm)^2 / 4, so
  Q_max = 1.26 m/s x 139 cm^2 = 0.0175 m^3/s (it reproduces Re = 976).  Fluid mass unspecified (NaN).

No preliminary gap is published for the large-scale valves; their sweeps start at 1 mm (the
result does not depend on it, test_valve_design.py).

Candidates.  Stages 1 to 4 (a 4-stage valve is the one the thesis eliminates by current) and
even wrap numbers from 4 (Fig. 3-13: "wrap numbers between 4-16"; 4-24 for the large valves).
All four thesis designs have even wraps (12, 10, 12, 16) -- a coil with an even number of
layers has both leads at the same flange.  With odd wraps allowed the same rule would pick 11
wraps for LST/AD275 (2.49 A, lambda 1.943 against 1.940) and 15 for LSL (2.29 A, 1.814 against
1.812), so the thesis evidently swept even numbers only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mr_core.block import ParameterError
from mr_damper_model.fluids import AD57, AD275, MRFluid, extra_fluid_mass
from mr_damper_model.magnetic_circuit import Candidates, Packaging, optimise

RE_CRITICAL = 1000.0
"""Approximate critical Reynolds number of parallel-plate flow (thesis Sec. 3.5.2)."""


@dataclass(frozen=True)
class ValvePreset:
    """Inputs of one thesis valve design (SI units); see the module docstring."""

    name: str
    description: str
    packaging: Packaging
    fluid: MRFluid
    flow_rate: float                 # Q_max (m^3/s)
    dp_max: float                    # desired dP at (Q_max, tau_y_max) (Pa)
    gap0: float                      # gap at which the sweep starts (m)
    fluid_volume: float | None       # strut fluid volume (m^3), None if unknown
    wraps: tuple[int, ...]
    stages: tuple[int, ...] = (1, 2, 3, 4)


PRESETS = {p.name: p for p in (
    ValvePreset("i23", "I-23 nose gear, AD57 (thesis Sec. 3.6, Table 3-3)", Packaging(0.036, 0.045), AD57,
                flow_rate=2.0e-3, dp_max=12.2e6, gap0=0.57e-3, fluid_volume=333e-6, wraps=tuple(range(4, 17, 2))),
    ValvePreset("lst-ad57", "large-scale telescopic gear, AD57 (thesis Sec. 3.7.1, Table 3-5)",
                Packaging(0.111, 0.100), AD57, flow_rate=0.0291, dp_max=19.3e6, gap0=1.0e-3, fluid_volume=6.2e-3,
                wraps=tuple(range(4, 25, 2))),
    ValvePreset("lst-ad275", "large-scale telescopic gear, AD275 (thesis Sec. 3.7.1, Table 3-5)",
                Packaging(0.111, 0.100), AD275, flow_rate=0.0291, dp_max=19.3e6, gap0=1.0e-3, fluid_volume=6.2e-3,
                wraps=tuple(range(4, 25, 2))),
    ValvePreset("lsl-ad275", "large-scale levered gear, AD275 (thesis Sec. 3.7.2, Table 3-5)",
                Packaging(0.133, 0.050), AD275, flow_rate=1.26 * math.pi / 4.0 * 0.133 ** 2, dp_max=21.6e6,
                gap0=1.0e-3, fluid_volume=None, wraps=tuple(range(4, 25, 2))),
)}


def preset(name: str) -> ValvePreset:
    """The preset called ``name``; :class:`~mr_core.block.ParameterError` lists the known ones."""
    if name not in PRESETS:
        raise ParameterError(f"unknown valve preset {name!r}; known: {', '.join(PRESETS)}")
    return PRESETS[name]


def design(name: str, gap0: float | None = None) -> Candidates:
    """The optimised design of preset ``name`` (scalar arrays), its sweep starting at ``gap0`` (m)."""
    p = preset(name)
    return optimise(p.packaging, p.fluid, p.flow_rate, p.dp_max, p.gap0 if gap0 is None else gap0,
                    p.stages, p.wraps)


def size_valve(name: str) -> dict:
    """Geometry and performance of preset ``name``'s optimised valve, in the units of Tables 3-3/3-5."""
    p, d = preset(name), design(name)
    g, c = d.geometry, d.circuit
    fluid_mass = math.nan if p.fluid_volume is None else extra_fluid_mass(p.fluid, p.fluid_volume)
    return {
        "stages": int(g.stages), "wraps": int(g.wraps), "coil_width_mm": float(g.coil_width) * 1e3,
        "gap_mm": float(g.gap) * 1e3, "t_a_mm": float(g.core_radius) * 1e3, "t_b_mm": float(g.flange_height) * 1e3,
        "mean_diameter_mm": float(g.mean_diameter) * 1e3, "delta": float(g.delta), "turns": int(g.turns),
        "B_s_T": float(c.b_steel), "current_A": float(c.current), "power_W": float(c.power),
        "dP_mpa": float(d.pressure_drop) * 1e-6, "control_ratio": float(d.control_ratio),
        "reynolds": float(d.reynolds), "tau_ms": float(c.time_constant) * 1e3,
        "valve_mass_kg": float(g.valve_mass), "extra_fluid_mass_kg": fluid_mass,
    }
