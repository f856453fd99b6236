"""The MR valve as the strut's flow element (Sec. 3.3.1) and the Ch. 4 prototype preset."""

import numpy as np
import pytest

from mr_damper_model import mr_valve
from mr_damper_model.mr_valve import AnnularValve
from mr_damper_model.oleo_strut import MR_VALVE_PRESETS, STRUT_PRESETS, MRValveElement, _valve_flow, strut_model


def test_mr_valve_element_is_the_buckingham_valve():
    m = strut_model({**STRUT_PRESETS["i23"], "flow_element": "mr_valve"})
    assert isinstance(m.element, MRValveElement)
    valve = m.element.valve
    dp = np.linspace(-15e6, 15e6, 31)
    np.testing.assert_allclose(m.element.flow(dp, 55e3), valve.flow_rate(dp, 55e3))
    q = m.element.flow(np.array([12e6]), 55e3)
    assert m.element.pressure_drop(q, 55e3)[0] == pytest.approx(12e6, rel=1e-9)
    # it plugs below the yield pressure, and flows like a Newtonian gap at tau_y = 0
    assert m.element.flow(np.array([0.5 * valve.yield_pressure(55e3)]), 55e3)[0] == 0.0
    assert m.element.flow(np.array([1e5]), 0.0)[0] > 0.0


def test_ch4_prototype_preset_uses_its_table_4_1_valve():
    m = strut_model(STRUT_PRESETS["ch4_prototype"])
    valve = m.element.valve
    assert isinstance(valve, AnnularValve)
    assert (valve.gap, valve.mean_diameter, valve.viscosity) == (0.6e-3, 20.42e-3, 0.14)
    assert float(m.beta) == 0.3e9 and float(m.m) == 1.33 and float(m.v_a0) == pytest.approx(66e-6)


def test_ch4_prototype_valve_active_length_is_one_stage_2_t_b():
    """Table 4-1, one stage: Eq. 3-19 gives l_a = 2 t_b = t_a = 5.79 mm (not 2 t_a), the rest of l = 14 mm inactive."""
    valve = strut_model(STRUT_PRESETS["ch4_prototype"]).element.valve
    table = MR_VALVE_PRESETS["ch4_prototype"]
    assert valve.active_length == pytest.approx(table["t_a"])
    assert valve.active_length == pytest.approx(2.0 * table["t_b"], rel=2e-3)  # t_b = 2.89 mm is t_a / 2 rounded
    assert valve.active_length + valve.inactive_length == pytest.approx(table["l"])


@pytest.mark.parametrize("tau_y", [0.0, 16e3, 43e3])
def test_ch4_prototype_quasi_steady_drop_is_eq_3_6(tau_y):
    """The corrected prototype valve's drop against Eq. 3-6 solved directly (the cubic in dP, its root above
    the yield pressure) over the active length, plus the Newtonian drop over the inactive length."""
    valve = strut_model(STRUT_PRESETS["ch4_prototype"]).element.valve
    h, b, mu = valve.gap, np.pi * valve.mean_diameter, valve.viscosity
    l_a, l_i = valve.active_length, valve.inactive_length
    for q in (1e-6, 1e-5, 1e-4):  # 0.0016-0.16 m/s on the 28 mm bore
        newtonian = 12.0 * mu * l_a * q / (b * h ** 3)
        a = l_a * tau_y / h
        roots = np.roots([1.0, -(newtonian + 3.0 * a), 0.0, 4.0 * a ** 3])  # Eq. 3-6
        active = max(r.real for r in roots if abs(r.imag) < 1e-6 * abs(r) and r.real >= 2.0 * a)
        expected = active + 12.0 * mu * l_i * q / (b * h ** 3)
        assert valve.pressure_drop(np.array([q]), tau_y)[0] == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("preset", ["i23", "ch4_prototype"])
def test_kernel_valve_law_is_the_valve_bit_for_bit(preset):
    """The strut kernel's scalar twin of ``AnnularValve.flow_rate`` (kept in oleo_strut.py, where numba's cache
    sees it) gives the valve's flow exactly: same Newton iteration, tolerance and plug; here in Python, compiled in
    tests/test_kernel_contract.py."""
    valve = strut_model({**STRUT_PRESETS[preset], "flow_element": "mr_valve"}, 1).element.valve
    consts = (valve.active_length[0], valve.gap[0], (valve.inactive_length / valve.active_length)[0],
              valve.circumference[0], (valve.gap ** 3)[0], (12.0 * valve.viscosity * valve.active_length)[0])
    for tau in (0.0, 1.0, 6e3, 55e3):
        p_yield = float(valve.yield_pressure(tau)[0])
        mags = np.concatenate([np.geomspace(1e-3, 5e7, 60), p_yield * np.array([0.5, 0.999999, 1.0, 1.000001, 2.0])])
        for dp in np.concatenate([[0.0], mags, -mags]):
            want = valve.flow_rate(np.array([dp]), tau)[0]
            got = _valve_flow(dp, tau, *consts, mr_valve._STEP_TOL, mr_valve._MAX_ITER)
            assert got == want or (np.isnan(got) and np.isnan(want)), (tau, dp, got, want)
