"""MR valve sizing against thesis Tables 3-3 and 3-5 (Sec. 3.5-3.7, Fig. 3-13); fluids and 1018 steel."""

import math

import numpy as np
import pytest

from mr_core.block import ParameterError
from mr_damper_model.fluids import (
    AD57,
    AD275,
    MU_0,
    STEEL_1018_B,
    STEEL_1018_H,
    MRFluid,
    extra_fluid_mass,
    steel_field_strength,
)
from mr_damper_model.magnetic_circuit import (
    CURRENT_LIMIT,
    choose,
    circuit_performance,
    evaluate,
    optimise,
    stage_geometry,
    sweep,
    tune_gap,
)
from mr_damper_model.valve_design import PRESETS, design, preset, size_valve
from mr_damper_model.valve_design_plots import plot_design_sweep

KEYS = ("stages", "wraps", "coil_width_mm", "gap_mm", "t_a_mm", "t_b_mm", "mean_diameter_mm", "delta", "turns",
        "B_s_T", "current_A", "power_W", "dP_mpa", "control_ratio", "reynolds", "tau_ms", "valve_mass_kg",
        "extra_fluid_mass_kg")
GEOMETRY = ("coil_width_mm", "gap_mm", "t_a_mm", "t_b_mm", "mean_diameter_mm", "delta")
EXACT = ("stages", "wraps", "turns")

TABLE_3_3 = {"stages": 3, "wraps": 12, "coil_width_mm": 6.19, "gap_mm": 0.59, "t_a_mm": 8.88, "t_b_mm": 4.44,
             "mean_diameter_mm": 30.72, "delta": 0.59, "turns": 132, "B_s_T": 1.2, "current_A": 2.6,
             "power_W": 16.5, "dP_mpa": 12.3, "control_ratio": 2.26, "reynolds": 680.0, "tau_ms": 19.0,
             "valve_mass_kg": 0.4, "extra_fluid_mass_kg": 0.8}
# Relative tolerances of the brief for Table 3-3 (geometry 1 %, turns exact, ...).
TOL_3_3 = {**dict.fromkeys(GEOMETRY, 0.01), "dP_mpa": 0.03, "control_ratio": 0.03, "reynolds": 0.05,
           "B_s_T": 0.05, "current_A": 0.10, "power_W": 0.20, "tau_ms": 0.30}

TABLE_3_5 = {
    "lst-ad57": {"stages": 2, "wraps": 10, "coil_width_mm": 5.16, "gap_mm": 1.12, "t_a_mm": 35.97, "t_b_mm": 17.98,
                 "mean_diameter_mm": 83.38, "delta": 0.72, "turns": 270, "B_s_T": 0.81, "current_A": 2.28,
                 "power_W": 56.0, "dP_mpa": 19.4, "control_ratio": 2.05, "reynolds": 3644.0, "tau_ms": 72.0,
                 "valve_mass_kg": 7.7, "extra_fluid_mass_kg": 15.0},
    "lst-ad275": {"stages": 2, "wraps": 12, "coil_width_mm": 6.19, "gap_mm": 1.38, "t_a_mm": 35.26, "t_b_mm": 17.63,
                  "mean_diameter_mm": 84.3, "delta": 0.71, "turns": 336, "B_s_T": 0.84, "current_A": 2.21,
                  "power_W": 65.0, "dP_mpa": 19.4, "control_ratio": 1.94, "reynolds": 1955.0, "tau_ms": 74.0,
                  "valve_mass_kg": 7.7, "extra_fluid_mass_kg": 16.7},
    "lsl-ad275": {"stages": 1, "wraps": 16, "coil_width_mm": 8.26, "gap_mm": 0.82, "t_a_mm": 42.27, "t_b_mm": 21.13,
                  "mean_diameter_mm": 101.86, "delta": 0.85, "turns": 224, "B_s_T": 0.84, "current_A": 2.16,
                  "power_W": 25.0, "dP_mpa": 21.6, "control_ratio": 1.81, "reynolds": 976.0, "tau_ms": 91.0,
                  "valve_mass_kg": 5.5, "extra_fluid_mass_kg": math.nan},
}
# Tolerances achieved against Table 3-5 (relative).  The AD275 LST gap rounds to 1.39 mm (thesis 1.38 mm):
# its tuned gap, 1.3856 mm, lies almost midway, hence the 1.2 % on dP.  The valve mass model (steel + copper)
# is 3-6 % below the thesis' figures, which are equal for both LST valves (an envelope estimate).
TOL_3_5 = {**dict.fromkeys(GEOMETRY, 0.01), "B_s_T": 0.01, "current_A": 0.01, "power_W": 0.015, "dP_mpa": 0.015,
           "control_ratio": 0.01, "reynolds": 0.005, "tau_ms": 0.01, "valve_mass_kg": 0.06,
           "extra_fluid_mass_kg": 0.005}


def compare(name, ours, thesis, tol):
    """Print ours vs thesis with the relative deviation; return the keys outside ``tol``."""
    print(f"\n{name}: {'quantity':<20}{'ours':>11}{'thesis':>10}{'dev %':>8}{'tol %':>7}")
    bad = []
    for key in KEYS:
        dev = ours[key] / thesis[key] - 1.0 if thesis[key] else 0.0
        limit = 0.0 if key in EXACT else tol.get(key, math.inf)
        mark = "" if math.isnan(thesis[key]) or abs(dev) <= limit else "  <-- outside"
        tol_s = "exact" if key in EXACT else ("-" if math.isinf(limit) else f"{100 * limit:.1f}")
        print(f"{'':6}{key:<20}{ours[key]:>11.4g}{thesis[key]:>10.4g}{100 * dev:>8.2f}{tol_s:>7}{mark}")
        if mark:
            bad.append(key)
    return bad


def test_size_valve_returns_exactly_the_documented_keys():
    result = size_valve("i23")
    assert tuple(result) == KEYS
    assert all(isinstance(result[k], int) for k in EXACT)
    with pytest.raises(ParameterError, match="known: i23, lst-ad57, lst-ad275, lsl-ad275"):
        size_valve("a380")


def test_i23_reproduces_table_3_3():
    assert compare("I-23 vs Table 3-3", size_valve("i23"), TABLE_3_3, TOL_3_3) == []


@pytest.mark.parametrize("name", list(TABLE_3_5))
def test_large_scale_designs_compare_with_table_3_5(name):
    assert compare(f"{name} vs Table 3-5", size_valve(name), TABLE_3_5[name], TOL_3_5) == []


def test_fig_3_13_design_choice_for_the_i23():
    """At the preliminary gap: > 12 wraps saturate the steel, 4 stages or < 12 wraps need too much current."""
    p = preset("i23")
    c = sweep(p.packaging, p.fluid, p.flow_rate, p.gap0, p.stages, p.wraps)
    n, w, b_s, current = c.geometry.stages, c.geometry.wraps, c.circuit.b_steel, c.circuit.current
    assert np.all((b_s > 1.3) == (w > 12))
    assert np.all(current[n == 4] > 1.4 * CURRENT_LIMIT)
    assert np.all(current[(n == 3) & (w < 12)] > 3.0)
    assert np.all(c.control_ratio[n == 3] > c.control_ratio[n == 1].max())
    i = choose(c)
    assert (n[i], w[i]) == (3, 12)
    print(f"\nI-23 at h = 0.57 mm: 3 x 12 chosen, I = {current[i]:.3f} A, lambda = {c.control_ratio[i]:.3f}")


def test_current_limit_margins_of_the_thesis_choices():
    """The 2.625 A limit separates every thesis choice from its better-lambda rival, by < 1 % for two of them."""
    rivals = {"i23": (3, 10), "lst-ad57": (2, 8), "lst-ad275": (2, 10), "lsl-ad275": (1, 14)}
    print(f"\ncurrent limit {CURRENT_LIMIT} A: thesis choice and its even-wrap rival at the tuned gap")
    for name, (n, w) in rivals.items():
        p, best = preset(name), design(name)
        rival = evaluate(p.packaging, p.fluid, n, w, best.geometry.gap, p.flow_rate)
        chosen_i, rival_i = float(best.circuit.current), float(rival.circuit.current)
        print(f"  {name:<10} {int(best.geometry.stages)} x {int(best.geometry.wraps):>2}: {chosen_i:.3f} A"
              f"   rival {n} x {w:>2}: {rival_i:.3f} A, lambda {float(rival.control_ratio):.3f}"
              f" > {float(best.control_ratio):.3f}")
        assert chosen_i <= CURRENT_LIMIT < rival_i
        assert rival.control_ratio > best.control_ratio


def test_odd_wraps_would_change_two_choices():
    picks = {}
    for name in ("lst-ad275", "lsl-ad275"):
        p = preset(name)
        best = optimise(p.packaging, p.fluid, p.flow_rate, p.dp_max, p.gap0, p.stages, range(4, 25))
        picks[name] = (int(best.geometry.stages), int(best.geometry.wraps))
    assert picks == {"lst-ad275": (2, 11), "lsl-ad275": (1, 15)}


@pytest.mark.parametrize("name", list(PRESETS))
def test_design_does_not_depend_on_the_start_gap(name):
    reference = size_valve(name)
    for gap0 in (0.6e-3, 1.6e-3):
        d = design(name, gap0)
        assert (int(d.geometry.stages), int(d.geometry.wraps)) == (reference["stages"], reference["wraps"])
        assert float(d.geometry.gap) * 1e3 == pytest.approx(reference["gap_mm"], abs=1e-12)


def test_critical_areas_are_equal_and_tuned_gap_meets_dp_max():
    for name, p in PRESETS.items():
        d = design(name)
        n, w, gap = int(d.geometry.stages), int(d.geometry.wraps), float(d.geometry.gap)
        a1, a2, a3 = d.geometry.critical_areas
        np.testing.assert_allclose([a2, a3], [a1, a1], rtol=1e-12)
        root = tune_gap(p.packaging, p.fluid, n, w, p.flow_rate, p.dp_max, gap, step=0.0)
        exact = evaluate(p.packaging, p.fluid, n, w, root, p.flow_rate)
        assert float(exact.pressure_drop) == pytest.approx(p.dp_max, rel=1e-9)
        assert abs(root - gap) <= 0.5e-5
        print(f"\n{name}: tuned gap {root * 1e3:.4f} mm -> {gap * 1e3:.2f} mm, I = {float(exact.circuit.current):.4f} A"
              f" at the unrounded gap")


def test_carlson_bh_curve_lowers_the_i23_current():
    """Sec. 4.4: Carlson's B_f-H_f (Eq. 4-1) needs less field than Fraunhofer's 236 kA/m at 0.7 T."""
    d = design("i23")
    h_carlson = float(AD57.field_strength(AD57.b_at_tau_max))
    current = float(circuit_performance(d.geometry, AD57, h_fluid=h_carlson).current)
    print(f"\nI-23: H_f(0.7 T) = {h_carlson / 1e3:.0f} kA/m (Carlson) -> I = {current:.2f} A "
          f"(datasheet 236 kA/m: {float(d.circuit.current):.2f} A)")
    assert 140e3 < h_carlson < 160e3
    assert current < 0.75 * float(d.circuit.current)


def test_fluid_curves():
    h = np.array([0.0, 50e3, 236e3, 1e6])
    b = AD57.flux_density(h)
    expected = 1.91 * 0.35 ** 1.133 * (1.0 - np.exp(-10.97 * MU_0 * h)) + MU_0 * h
    np.testing.assert_allclose(b, expected, rtol=1e-14)
    np.testing.assert_allclose(AD57.field_strength(b), h, rtol=1e-13)
    np.testing.assert_array_equal(AD275.flux_density(-h), -AD275.flux_density(h))
    tau = AD57.yield_stress([0.0, 0.35, 0.7, 1.0, -0.7])
    np.testing.assert_allclose(tau, [0.0, 27.5e3, 55e3, 55e3, 55e3])
    assert np.all(np.diff(AD275.yield_stress(np.linspace(0.0, 1.0, 101))) >= 0.0)
    assert AD275.yield_stress(0.7) == 65e3
    assert extra_fluid_mass(AD57, 333e-6) == pytest.approx(0.805, abs=1e-3)
    with pytest.raises(ParameterError, match="viscosity"):
        MRFluid("bad", viscosity=-1.0, density=3000.0, bulk_modulus=1e9, tau_y_max=5e4, b_at_tau_max=0.7,
                h_at_tau_max=2e5, volume_fraction=0.3)


def test_steel_curve_is_monotone_and_through_its_points():
    np.testing.assert_allclose(steel_field_strength(STEEL_1018_B), STEEL_1018_H, rtol=1e-14)
    b = np.linspace(-3.0, 3.0, 601)
    assert np.all(np.diff(steel_field_strength(b)) > 0.0)
    assert steel_field_strength(2.53) == pytest.approx(STEEL_1018_H[-1] + 0.1 / MU_0)


def test_geometry_rejects_bad_input():
    p = preset("i23").packaging
    with pytest.raises(ParameterError, match="stages"):
        stage_geometry(p, 0, 12, 0.59e-3)
    with pytest.raises(ParameterError, match="no room for a coil"):
        evaluate(p, AD57, 8, 12, 0.59e-3, 2e-3)


def test_plot_design_sweep_writes_a_png(tmp_path):
    path = plot_design_sweep("i23", tmp_path / "fig_3_13.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
