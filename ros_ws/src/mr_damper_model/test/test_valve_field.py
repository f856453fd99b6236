"""The current-to-yield-stress element: Eq. 3-25 solved, Carlson's curve, the 43 kPa calibration, the Eq. 4-2 lag."""

import numpy as np
import pytest

from mr_core.block import ParameterError
from mr_damper_model.fluids import AD57, steel_field_strength
from mr_damper_model.magnetic_circuit import steel_path_length
from mr_damper_model.valve_field import ValveField, fluid_flux_density

TABLE_4_1 = dict(turns=136, gap=0.6e-3, core_radius=5.79e-3, flange_height=2.89e-3, mean_diameter=20.42e-3)
PATH = steel_path_length(14e-3, 5.79e-3, 2.89e-3, 0.5 * (20.42e-3 - 0.6e-3) - 5.79e-3, 0.6e-3, 28e-3)


def test_flux_density_solves_kirchhoff_eq_3_25():
    current = np.array([0.1, 0.5, 1.0, 2.0])
    b = fluid_flux_density(current, steel_path=PATH, **TABLE_4_1)
    ratio = TABLE_4_1["mean_diameter"] * TABLE_4_1["flange_height"] / TABLE_4_1["core_radius"] ** 2  # A_f / A_1
    mmf = steel_field_strength(b * ratio) * PATH + 2.0 * AD57.field_strength(b) * TABLE_4_1["gap"]
    assert mmf == pytest.approx(136 * current, rel=1e-9)
    assert np.all(np.diff(b) > 0.0)


def test_one_amp_gives_the_identified_yield_stress_and_the_map_saturates():
    block = ValveField()
    block.reset({}, 1)
    assert block.static_yield_stress(1.0)[0] == pytest.approx(43e3, rel=1e-12)
    taus = block.static_yield_stress(np.linspace(0.0, 2.5, 26)[:, None])[:, 0]
    assert np.all(np.diff(taus) >= 0.0) and taus[0] == pytest.approx(0.0, abs=1e-9)
    assert taus[-1] == pytest.approx(taus[-3])                 # B_f beyond 0.7 T: AD57's maximum
    low = AD57.yield_stress(fluid_flux_density(np.array([0.005, 0.01]), steel_path=PATH, **TABLE_4_1))
    assert low[0] / low[1] == pytest.approx(0.25, rel=0.01)         # ~ I^2 at low field
    block.reset({"tau_y_1A": 16e3}, 1)
    assert block.static_yield_stress(1.0)[0] == pytest.approx(16e3)


def test_table_is_within_1e_4_of_the_solved_map():
    block = ValveField()
    block.reset({}, 1)
    current = np.linspace(0.013, 2.49, 97)
    b = fluid_flux_density(current, steel_path=PATH, **TABLE_4_1)
    b_1a = fluid_flux_density(np.array([1.0]), steel_path=PATH, **TABLE_4_1)
    exact = 43e3 * AD57.yield_stress(b) / AD57.yield_stress(b_1a)
    got = block.static_yield_stress(current[:, None])[:, 0]
    assert np.max(np.abs(got - exact)) < 1e-4 * 43e3


def test_first_order_lag_eq_4_2():
    h, tau = 1e-5, 1.8e-3
    block = ValveField()
    block.reset({"tau": tau}, 1)
    ys = []
    for _ in range(int(round(tau / h))):
        block.step({"landing/current_cmd": np.array([1.0])}, h)
        ys.append(block.output({}, h)["landing/yield_stress_cmd"][0])
    assert ys[-1] == pytest.approx(43e3 * (1.0 - np.exp(-1.0)), rel=1e-9)
    block.reset({"tau": 0.0}, 1)
    block.step({"landing/current_cmd": np.array([1.0])}, h)
    assert block.output({}, h)["landing/yield_stress_cmd"][0] == pytest.approx(43e3)


def test_bad_geometry_is_refused():
    with pytest.raises(ParameterError, match="t_b <= t_a"):
        ValveField().reset({"flange_height": 6e-3}, 1)


def test_defaults_are_the_ch4_prototype_valve():
    from mr_damper_model.oleo_strut import MR_VALVE_PRESETS

    table = MR_VALVE_PRESETS["ch4_prototype"]
    defaults = {s.name: s.default for s in ValveField.PARAMS}
    assert defaults["tau_y_1A"] == table["tau_y_1A"] and defaults["tau"] == table["tau"] == 1.8e-3
    assert (defaults["turns"], defaults["gap"], defaults["core_radius"], defaults["flange_height"],
            defaults["mean_diameter"], defaults["length"], defaults["outer_diameter"]) == (
        table["N"], table["h"], table["t_a"], table["t_b"], table["d"], table["l"], table["D_p"])
