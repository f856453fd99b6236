"""Targets of the dynamic MR damper (thesis Sec. 5.2, Fig. 5-1(b), Fig. 2-7) and the viscous damper."""

import numpy as np
import pytest

from mr_core.block import ParameterError
from mr_damper_model.dynamic_damper import MRDamper
from mr_damper_model.sine_response import sine_response, summary
from mr_damper_model.viscous_damper import ViscousDamper

M_ISO, K_ISO = 115.0, 113.5e3          # thesis Sec. 5.5.1 mass-isolator
C_CRIT = 2.0 * np.sqrt(K_ISO * M_ISO)  # 7226 Ns/m


def drive(block, x, v, current, h):
    """Step ``block`` through sampled inputs (rows = steps); return the forces at t_1 .. t_N."""
    out = []
    for xk, vk, ik in zip(x, v, current):
        u = {"damper/displacement": np.atleast_1d(xk), "damper/velocity": np.atleast_1d(vk),
             "damper/current_cmd": np.atleast_1d(ik)}
        block.step(u, h)
        out.append(block.output(u, h)["damper/force"])  # the force at the step's end
    return np.array(out)


def sine_inputs(freq, amp, duration, h, current):
    t = np.arange(round(duration / h)) * h
    w = 2.0 * np.pi * freq
    return amp * np.sin(w * t), amp * w * np.cos(w * t), np.full(t.size, current)


def quasi_steady(current, velocity, params=None, duration=0.3, h=1e-3):
    """Force after driving the dynamic block at constant velocity until steady, and its last change."""
    damper = MRDamper()
    damper.reset(params)
    t = np.arange(round(duration / h)) * h
    f = drive(damper, velocity * t, np.full(t.size, velocity), np.full(t.size, current), h)[:, 0]
    return f[-1], abs(f[-1] - f[-10])


def test_off_state_damping_ratio_on_isolator():
    for amp_mm in (2.0, 5.0, 10.0):
        s = summary(sine_response(0.0, 5.0, amp_mm))
        c_eq = s["energy_per_cycle_J"] / (np.pi * 2.0 * np.pi * 5.0 * (amp_mm * 1e-3) ** 2)
        print(f"0 A, 5 Hz, {amp_mm} mm: C_eq = {c_eq:.0f} Ns/m, zeta = {c_eq / C_CRIT:.3f}")
        if amp_mm == 5.0:
            assert 0.08 <= c_eq / C_CRIT <= 0.12


def test_quasi_steady_force_targets():
    f_on, drift_on = quasi_steady(1.0, 0.05)
    f_off, drift_off = quasi_steady(0.0, 0.2)
    print(f"quasi-steady: 1 A, 0.05 m/s -> {f_on:.0f} N; 0 A, 0.2 m/s -> {f_off:.0f} N")
    assert drift_on < 1e-3 and drift_off < 1e-3
    assert f_on >= 1000.0
    assert f_off <= 400.0


def test_force_saturates_with_current():
    f = {i: quasi_steady(i, 0.1)[0] for i in (0.0, 0.5, 1.5, 2.0)}
    low, high = f[0.5] - f[0.0], f[2.0] - f[1.5]
    print(f"quasi-steady at 0.1 m/s: {', '.join(f'{i} A {v:.0f} N' for i, v in f.items())}; "
          f"increments 0->0.5 A {low:.0f} N, 1.5->2 A {high:.0f} N")
    assert 1500.0 <= f[2.0] <= 2000.0
    assert high < 0.25 * low


def test_pre_yield_hysteresis_and_ripples_at_10hz_2mm():
    r = sine_response(1.0, 10.0, 2.0)
    peak = np.max(np.abs(r["F"]))
    f_top = r["F"][np.argmin(np.where(r["x"] > 0, np.abs(r["v"]), np.inf))]   # v = 0 at x = +A
    f_bot = r["F"][np.argmin(np.where(r["x"] < 0, np.abs(r["v"]), np.inf))]   # v = 0 at x = -A
    area_fv = abs(np.sum(0.5 * (r["F"][1:] + r["F"][:-1]) * np.diff(r["v"])))
    f_qs = quasi_steady(1.0, np.max(r["v"]))[0]
    print(f"1 A, 10 Hz, 2 mm: peak {peak:.0f} N, F(v=0) {f_top:.0f} / {f_bot:.0f} N, "
          f"F/v loop area {area_fv:.1f} W, quasi-steady at v_max {f_qs:.0f} N")
    assert f_top - f_bot > 0.2 * peak
    assert area_fv > 0.1 * peak * np.max(r["v"])
    assert peak > 1.05 * f_qs          # fluid-inertia overshoot (underdamped ripples, Fig. 2-7)


def test_current_is_limited_to_0_2_amps():
    x, v, _ = sine_inputs(8.0, 3e-3, 0.3, 1e-3, 0.0)
    runs = {}
    for cmd in (-1.0, 0.0, 2.0, 5.0):
        damper = MRDamper()
        damper.reset()
        runs[cmd] = drive(damper, x, v, np.full(x.size, cmd), 1e-3)
    assert np.array_equal(runs[5.0], runs[2.0])
    assert np.array_equal(runs[-1.0], runs[0.0])
    assert not np.array_equal(runs[2.0], runs[0.0])


def test_field_lag():
    damper = MRDamper()
    damper.reset()
    t = np.arange(200) * 1e-3
    current = np.where(t < 0.1, 0.0, 2.0)
    f = drive(damper, 0.1 * t, np.full(t.size, 0.1), current, 1e-3)[:, 0]
    on = np.searchsorted(t, 0.1)
    print(f"0 -> 2 A step at 0.1 m/s: {f[on - 1]:.0f} N, +1 ms {f[on]:.0f} N, +100 ms {f[-1]:.0f} N")
    assert f[on] - f[on - 1] < 0.5 * (f[-1] - f[on - 1])
    assert abs(f[-1] - quasi_steady(2.0, 0.1)[0]) < 1.0


def test_convergence_halving_the_step():
    x, v, cur = sine_inputs(10.0, 2e-3, 0.5, 1e-3, 1.0)
    n_default = next(s.default for s in MRDamper.PARAMS if s.name == "n_sub")
    forces = {}
    for n_sub in (n_default, 2 * n_default):
        damper = MRDamper()
        damper.reset({"n_sub": n_sub})
        forces[n_sub] = drive(damper, x, v, cur, 1e-3)[:, 0]
    damper = MRDamper()
    damper.reset()
    xh, vh, ch = sine_inputs(10.0, 2e-3, 0.5, 5e-4, 1.0)
    f_half = drive(damper, xh, vh, ch, 5e-4)[1::2, 0]
    ref = forces[n_default]
    rms = np.sqrt(np.mean(ref ** 2))
    for name, other in ((f"n_sub {n_default} -> {2 * n_default}", forces[2 * n_default]), ("h 1 ms -> 0.5 ms", f_half)):
        rms_change = abs(np.sqrt(np.mean(other ** 2)) - rms) / rms
        rms_diff = np.sqrt(np.mean((other - ref) ** 2)) / rms
        print(f"convergence {name}: RMS force change {rms_change:.2e}, RMS difference {rms_diff:.2e}")
        # halving h also refines the held-velocity input itself (x2 linear over a step), hence 2 %
        assert rms_change < 0.01 and rms_diff < (0.02 if name.startswith("h ") else 0.01)


def test_batch_equals_single_runs():
    currents = np.array([0.3, 1.0, 1.7])
    x, v, _ = sine_inputs(10.0, 2e-3, 0.2, 1e-3, 0.0)
    damper = MRDamper()
    assert damper.reset(batch=3)["damper/force"].shape == (3,)
    batch = drive(damper, x, v, np.tile(currents, (x.size, 1)), 1e-3)
    for j, current in enumerate(currents):
        damper = MRDamper()
        damper.reset()
        assert np.array_equal(drive(damper, x, v, np.full(x.size, current), 1e-3)[:, 0], batch[:, j])


def test_batched_parameters_equal_single_runs():
    x, v, cur = sine_inputs(10.0, 2e-3, 0.2, 1e-3, 1.0)
    damper = MRDamper()
    damper.reset({"k": np.array([1e6, 4e6]), "tau": np.array([3e-3, 5e-3])})
    batch = drive(damper, x, v, cur, 1e-3)
    for j, (k, tau) in enumerate(((1e6, 3e-3), (4e6, 5e-3))):
        damper = MRDamper()
        damper.reset({"k": k, "tau": tau})
        assert np.array_equal(drive(damper, x, v, cur, 1e-3)[:, 0], batch[:, j])


def test_energy_is_dissipated():
    for current, freq, amp_mm in ((0.0, 5.0, 5.0), (1.0, 10.0, 2.0), (2.0, 2.0, 10.0), (0.5, 25.0, 1.0)):
        r = sine_response(current, freq, amp_mm)
        mean_power = np.mean((r["F"] * r["v"])[:-1])
        print(f"{current} A, {freq} Hz, {amp_mm} mm: mean F v = {mean_power:.2f} W")
        assert mean_power > 0.0


def test_rest_and_initial_state():
    damper = MRDamper()
    assert np.array_equal(damper.reset({"x0": 0.01})["damper/force"], [0.0])
    f = drive(damper, np.full(50, 0.01), np.zeros(50), np.full(50, 2.0), 1e-3)
    assert np.all(f == 0.0)


@pytest.mark.parametrize("params", [
    {"k": -1.0}, {"m_f": 0.0}, {"C_post": -5.0}, {"I_max": 3.0}, {"tau": 0.0}, {"n_sub": 2.5},
    {"n_sub": np.array([4, 8])}, {"C_pre": 500.0, "C_post": 700.0}, {"F_ysat": np.nan}, {"bogus": 1.0},
    {"k": np.array([1e6, 2e6]), "m_f": np.array([1.0, 2.0, 3.0])},
])
def test_bad_parameters_raise(params):
    with pytest.raises(ParameterError):
        MRDamper().reset(params)


def test_bad_step_length_raises():
    damper = MRDamper()
    damper.reset()
    with pytest.raises(ValueError, match="step length"):
        damper.step({"damper/displacement": np.zeros(1), "damper/velocity": np.zeros(1),
                     "damper/current_cmd": np.zeros(1)}, 0.0)


def test_viscous_damper():
    damper = ViscousDamper()
    assert np.array_equal(damper.reset(batch=2)["damper/force"], [0.0, 0.0])
    inputs = {"damper/displacement": np.zeros(1), "damper/velocity": np.array([0.1]),
              "damper/current_cmd": np.array([2.0])}
    assert np.array_equal(damper.output(inputs, 1e-3)["damper/force"], [200.0, 200.0])
    damper.set_runtime_params({"C_p": 1500.0})
    assert np.array_equal(damper.output(inputs, 1e-3)["damper/force"], [150.0, 150.0])
    damper.reset({"C_p": np.array([1000.0, 3000.0])})
    inputs["damper/velocity"] = np.array([0.2, -0.1])
    assert np.array_equal(damper.output(inputs, 1e-3)["damper/force"], [200.0, -300.0])
    for bad in (-1.0, 2e5):
        with pytest.raises(ParameterError):
            damper.set_runtime_params({"C_p": bad})


def test_changing_the_step_length_keeps_the_state():
    """Switching h mid-run (the fluid momentum is rescaled) matches a run at the fine step."""
    x, v, cur = sine_inputs(10.0, 2e-3, 0.2, 5e-4, 1.0)
    damper = MRDamper()
    damper.reset()
    fine = drive(damper, x, v, cur, 5e-4)[:, 0]
    damper.reset()
    coarse = drive(damper, x[:200:2], v[:200:2], cur[:200:2], 1e-3)[:, 0]
    mixed = np.concatenate([coarse, drive(damper, x[200:], v[200:], cur[200:], 5e-4)[:, 0]])
    err = np.sqrt(np.mean((mixed[100:] - fine[200:]) ** 2)) / np.sqrt(np.mean(fine ** 2))
    print(f"h 1 ms -> 0.5 ms mid-run: RMS difference {err:.2e}")
    assert err < 0.01


def test_force_scale_scales_what_the_graph_sees_not_the_damper():
    """Sec. 6.4: force_scale (0.36 there) multiplies the output force; the damper's own state is unscaled."""
    h, n = 1e-3, 400
    t = np.arange(n) * h
    x, v = 5e-3 * np.sin(2 * np.pi * 4 * t), 5e-3 * 2 * np.pi * 4 * np.cos(2 * np.pi * 4 * t)
    plain, scaled = MRDamper(), MRDamper()
    plain.reset({})
    scaled.reset({"force_scale": 0.36})
    f_plain = drive(plain, x, v, np.full(n, 1.0), h)
    f_scaled = drive(scaled, x, v, np.full(n, 1.0), h)
    np.testing.assert_allclose(f_scaled, 0.36 * f_plain, rtol=1e-12)
    np.testing.assert_array_equal(scaled._force, plain._force)
