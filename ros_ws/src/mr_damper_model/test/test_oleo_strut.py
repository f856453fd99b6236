"""The oleo-pneumatic strut of thesis Sec. 3.3: flow elements, state equations, integrator, drift, presets."""

from dataclasses import dataclass

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mr_core.block import ParameterError
from mr_damper_model.oleo_strut import (
    FLOW_ELEMENTS,
    STRUT_PRESETS,
    OleoStrut,
    Orifice,
    gas_volume,
    solve_implicit,
    strut_force,
    strut_model,
    strut_rhs,
)

I23 = STRUT_PRESETS["i23"]


@dataclass(frozen=True)
class TwoMethodElement:
    """An element with only ``flow`` and ``pressure_drop``, as an MR-valve adapter would be."""

    inner: object

    def flow(self, dP, tau_y):
        return self.inner.flow(dP, tau_y)

    def pressure_drop(self, Q, tau_y):
        return self.inner.pressure_drop(Q, tau_y)


@dataclass(frozen=True)
class BinghamSlit:
    """Linear Bingham valve: a plug below the yield pressure k tau_y, then resistance R."""

    R: float = 3.1e9
    k: float = 110.0

    def flow(self, dP, tau_y):
        return np.sign(dP) * np.maximum(np.abs(dP) - self.k * np.asarray(tau_y), 0.0) / self.R

    def pressure_drop(self, Q, tau_y):
        return np.sign(Q) * (self.k * np.asarray(tau_y) + self.R * np.abs(Q))


def drive(strut, x, v, h, tau=0.0):
    """Step ``strut`` through sampled strokes and rates; return the forces at t_1 .. t_N."""
    out = []
    for xk, vk in zip(x, v):
        u = {"landing/strut_displacement": np.atleast_1d(xk), "landing/strut_velocity": np.atleast_1d(vk),
             "landing/yield_stress_cmd": np.atleast_1d(tau)}
        strut.step(u, h)
        out.append(strut.output(u, h)["landing/strut_force"])  # the force at the step's end
    return np.array(out)


def test_orifice_is_eq_3_8_odd_and_invertible():
    ori = Orifice(C_d=0.52, area=0.25 * np.pi * 4.8e-3 ** 2, rho=872.6)
    dp = np.array([-1e7, -1e3, 0.0, 2.5e5, 1.2e7])
    q = ori.flow(dp)
    expected = 0.52 * 0.25 * np.pi * 4.8e-3 ** 2 * np.sqrt(2.0 / 872.6 * np.abs(dp)) * np.sign(dp)
    np.testing.assert_allclose(q, expected, rtol=1e-14)
    np.testing.assert_allclose(ori.flow(-dp), -q)
    np.testing.assert_allclose(ori.pressure_drop(q), dp, rtol=1e-12, atol=1e-9)


def test_implicit_solver_closed_form_generic_and_plug():
    ori = Orifice(C_d=0.52, area=1.8e-5, rho=872.6)
    rng = np.random.default_rng(0)
    a = 10.0 ** rng.uniform(8, 14, 200)            # dt (1/C1 + 1/C2), Pa s/m^3
    b = rng.normal(0.0, 1e7, 200)
    y = solve_implicit(ori, a, b, 0.0)
    np.testing.assert_allclose(y + a * ori.flow(y), b, rtol=1e-10, atol=1e-6)
    np.testing.assert_allclose(solve_implicit(TwoMethodElement(ori), a, b, 0.0), y, rtol=1e-8, atol=1e-3)
    valve, tau = BinghamSlit(), 55e3                 # yield pressure 6.05 MPa
    yb = solve_implicit(valve, a, b, tau)
    np.testing.assert_allclose(yb + a * valve.flow(yb, tau), b, rtol=1e-9, atol=1e-3)
    plug = np.abs(b) <= valve.k * tau
    assert plug.any() and (~plug).any()
    np.testing.assert_array_equal(yb[plug], b[plug])   # no flow: the whole drop stays across the plug


def test_rest_state_force_and_rhs():
    model = strut_model(I23)
    rest = np.array([9.5e5, 9.5e5])
    assert strut_force(rest, model) == pytest.approx(9.5e5 * 13.85e-4)
    np.testing.assert_allclose(strut_rhs(rest, 0.0, 0.0, 0.0, model), 0.0)
    assert gas_volume(9.5e5, model) == pytest.approx(170e-6)


def test_block_integrates_the_state_equations():
    """Constant 1 m/s compression for 60 ms: block vs Radau on strut_rhs (both compressibility forms)."""
    h, n = 1e-4, 600
    for form in ("full", "linear"):
        params = {**I23, "compressibility": form}
        model = strut_model(params)
        ref = solve_ivp(lambda t, p, mdl: strut_rhs(p, t, 1.0, 0.0, mdl), (0.0, n * h), [9.5e5, 9.5e5],
                        args=(model,), method="Radau", rtol=1e-10, atol=1e-3, dense_output=True)
        strut = OleoStrut()
        strut.reset(params)
        t = np.arange(n) * h
        f = drive(strut, t, np.ones(n), h)[:, 0]
        f_ref = strut_force(ref.sol(t + h), model)
        err = np.max(np.abs(f - f_ref)) / np.max(f_ref)
        print(f"{form}: peak {f.max():.0f} N, max error vs Radau {100 * err:.3f} %")
        assert err < 5e-3


def test_slow_compression_follows_the_gas_law():
    """At 1 mm/s and a stiff oil the strut is the gas spring: F = P_a0 (v_a0 / (v_a0 - a_2o x))^m a_2o."""
    strut = OleoStrut()
    strut.reset({**I23, "beta": 1e10, "n_sub": 1})
    h, n = 2e-2, 4000                              # 80 mm at 1 mm/s
    x = np.arange(1, n + 1) * h * 1e-3
    f = drive(strut, x - h * 1e-3, np.full(n, 1e-3), h)[:, 0]
    gas = 9.5e5 * (170e-6 / (170e-6 - 13.85e-4 * x)) ** 1.1 * 13.85e-4
    np.testing.assert_allclose(f, gas, rtol=5e-3)


def test_linear_compressibility_has_no_pressure_drift_full_form_drifts():
    """20 cycles of 0-50 mm at 10 Hz (up to 1.6 m/s, ~13 MPa across the orifice), then 0.5 s at rest.

    The full form (Eqs. 3-4/3-5 with the current volumes) loses fluid mass at every pass through
    the valve, so its equilibrium pressure at full extension drifts below P_a0 (thesis Sec. 3.3.1);
    the linearised v/beta form conserves volume exactly and returns to P_a0.
    """
    h, f, amp = 1e-3, 10.0, 0.025
    t = np.arange(round(20 / f / h)) * h
    w = 2.0 * np.pi * f
    drift = {}
    for form in ("full", "linear"):
        strut = OleoStrut()
        strut.reset({**I23, "compressibility": form})
        drive(strut, amp * (1.0 - np.cos(w * t)), amp * w * np.sin(w * t), h)
        drive(strut, np.zeros(500), np.zeros(500), h)
        p1, p2 = strut.pressures
        drift[form] = p1[0] / 9.5e5 - 1.0
        assert p2[0] == pytest.approx(p1[0], rel=1e-9)
    print(f"equilibrium pressure drift after 20 cycles: full {100 * drift['full']:.2f} %, "
          f"linear {100 * drift['linear']:.1e} %")
    assert drift["full"] < -0.03
    assert abs(drift["linear"]) < 1e-9


def test_l_stable_at_long_steps_for_stiff_oil():
    """beta = 1.7 GPa, one substep of 1 ms through the 1.6 m/s cycle: bounded, within 5 % of 20 us steps."""
    amp, w = 0.025, 20.0 * np.pi                    # 0-50 mm at 10 Hz
    forces = {}
    for h, n_sub in ((2e-5, 5), (1e-3, 1)):
        strut = OleoStrut()
        strut.reset({**I23, "beta": 1.7e9, "n_sub": n_sub})
        t = np.arange(round(0.1 / h)) * h
        forces[h] = (t + h, drive(strut, amp * (1.0 - np.cos(w * t)), amp * w * np.sin(w * t), h)[:, 0])
    (tf, ff), (tc, fc) = forces[2e-5], forces[1e-3]
    err = np.max(np.abs(fc - np.interp(tc, tf, ff))) / ff.max()
    print(f"h = 1 ms, 1 substep: max error {100 * err:.2f} % of the peak {ff.max():.0f} N")
    assert np.all(np.isfinite(fc)) and err < 0.05


def test_batch_matches_single_runs():
    betas = np.array([1.7e9, 0.8e9, 0.3e9])
    h, n = 1e-4, 400
    t = np.arange(n) * h
    x, v = 0.5 * (1.0 - np.cos(8.0 * t)) * 0.1, 0.4 * np.sin(8.0 * t)
    batch = OleoStrut()
    batch.reset({**I23, "beta": betas})
    fb = drive(batch, np.outer(x, np.ones(3)), np.outer(v, np.ones(3)), h)
    for i, beta in enumerate(betas):
        single = OleoStrut()
        single.reset({**I23, "beta": beta})
        np.testing.assert_allclose(fb[:, i], drive(single, x, v, h)[:, 0], rtol=1e-12)


@pytest.mark.parametrize("name", sorted(STRUT_PRESETS))
def test_presets_load(name):
    strut = OleoStrut()
    out = strut.reset(STRUT_PRESETS[name])
    p = STRUT_PRESETS[name]
    assert out["landing/strut_force"][0] == pytest.approx(p["P_a0"] * p["a_2o"])
    f = drive(strut, [0.0, 1e-4], [1.0, 1.0], 1e-4)
    assert np.all(np.isfinite(f)) and f[-1, 0] > out["landing/strut_force"][0]


@pytest.mark.parametrize("bad", [
    {"flow_element": "metering_pin"},
    {"compressibility": "acoustic"},
    {"beta": -1.0},
    {"m": 0.9},
    {"d_o": 0.05},                                # orifice larger than the piston area
    {"n_sub": 0},
    {"volume": 1.0},
])
def test_bad_params_raise(bad):
    with pytest.raises(ParameterError):
        OleoStrut().reset({**I23, **bad})
    with pytest.raises(ParameterError):
        strut_model({**I23, **bad})


def test_kernel_for_the_shipped_flow_elements_only(monkeypatch):
    """The compiled step covers the orifice and the MR valve (tests/test_kernel_contract.py compares it with
    ``step``); a strut with any other flow element has none and steps with numpy."""
    for element in FLOW_ELEMENTS:
        strut = OleoStrut()
        strut.reset({**I23, "flow_element": element})
        assert strut.kernel(1e-4) is not None and strut.output_kernel(1e-4) is not None
    monkeypatch.setitem(FLOW_ELEMENTS, "orifice", lambda p: BinghamSlit())
    strut = OleoStrut()
    strut.reset(I23)
    assert strut.kernel(1e-4) is None and strut.output_kernel(1e-4) is None


def test_pressures_are_published_and_seal_friction_is_in_the_force_only():
    """The two transducer pressures are the chambers' P_2 and P_1; F = Eq. 3-1 + F_f tanh(x' / v_f) (Sec. 4.5.3)."""
    runs = {}
    for friction in (0.0, 150.0):
        block = OleoStrut()
        block.reset({**STRUT_PRESETS["ch4_prototype"], "seal_friction": friction, "friction_velocity": 5e-3}, 1)
        x, h = 0.0, 1e-4
        for k in range(200):
            v = 0.05 * np.sin(2 * np.pi * 5.0 * k * h)
            block.step({"landing/strut_displacement": np.array([x]), "landing/strut_velocity": np.array([v]),
                        "landing/yield_stress_cmd": np.array([20e3])}, h)
            x += v * h
        out = block.output({}, h)
        p1, p2 = block.pressures
        assert out["landing/pressure_fluid"] == pytest.approx(p2, rel=0, abs=0)
        assert out["landing/pressure_gas"] == pytest.approx(p1, rel=0, abs=0)
        runs[friction] = (out, v)
    (plain, _), (rough, v) = runs[0.0], runs[150.0]
    assert rough["landing/pressure_fluid"] == plain["landing/pressure_fluid"]
    friction = rough["landing/strut_force"] - plain["landing/strut_force"]
    assert friction == pytest.approx(150.0 * np.tanh(v / 5e-3), rel=1e-12)
