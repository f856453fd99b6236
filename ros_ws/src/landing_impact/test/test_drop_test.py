"""The landing impact model of thesis Sec. 3.4 with the passive I-23 strut: reference, coupling, physics."""

from dataclasses import dataclass

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from landing_impact.drop_test import (
    DROP_PRESETS,
    RECOMMENDED_H,
    DropTest,
    critical_acceleration,
    drop_test_rhs,
    energy_balance,
    locked_acceleration,
    monolithic_reference,
    simulate_coupled,
    simulate_drops,
)
from mr_core.block import ParameterError
from mr_damper_model.oleo_strut import FLOW_ELEMENTS, STRUT_PRESETS, OleoStrut

STRUT, DROP = STRUT_PRESETS["i23"], DROP_PRESETS["i23"]     # passive worst case, C_d = 0.52, beta = 1.7 GPa
LADDER = (1e-3, 5e-4, 2e-4, 1e-4)


@pytest.fixture(scope="module")
def reference():
    return monolithic_reference(STRUT, DROP)


@pytest.fixture(scope="module")
def coupled():
    return simulate_coupled(STRUT, DROP, RECOMMENDED_H)


def errors(run, ref):
    return {k: run.summary[k] / ref.summary[k] - 1.0 for k in ("peak_force_N", "max_stroke_m")}


def test_drop_test_rhs_is_eqs_3_9_to_3_12():
    p = {"m_p": 473.0, "m_w": 4.7, "L": 3120.0, "c": 8e6, "r": 2.26, "g": 9.81}
    state, fs = np.array([0.08, 1.0, 0.05, -0.3]), 9000.0
    ft = 8e6 * 0.05 ** 2.26
    free = drop_test_rhs(state, fs, False, p)
    np.testing.assert_allclose(free, [1.0, (473 * 9.81 - 3120 - fs) / 473, -0.3, (4.7 * 9.81 - ft + fs) / 4.7])
    locked = drop_test_rhs(state, fs, True, p)
    a = ((473 + 4.7) * 9.81 - 3120 - ft) / (473 + 4.7)
    np.testing.assert_allclose(locked[[1, 3]], [a, a])
    assert locked_acceleration(0.05, p) == pytest.approx(a)
    assert critical_acceleration(9.5e5 * 13.85e-4, p) == pytest.approx((473 * 9.81 - 3120 - 9.5e5 * 13.85e-4) / 473)
    assert drop_test_rhs(np.array([0.0, 0.0, -0.01, 0.0]), 0.0, False, p)[3] == pytest.approx(9.81)   # airborne


def test_block_step_matches_ode_with_held_force():
    plant = DropTest()
    plant.reset(DROP)
    p = {**DROP, "g": 9.81}
    y = np.array([0.0, 2.43, 0.0, 2.43])
    rng = np.random.default_rng(1)
    h = RECOMMENDED_H
    for k in range(400):                            # locked, then free with forces around the unlock
        fs = 1316.0 if k < 60 else 4000.0 + rng.normal(0.0, 500.0)
        locked = bool(plant.locked[0])
        out = plant.step({"landing/strut_force": np.array([fs])}, h)
        y = solve_ivp(lambda t, s, f, lk: drop_test_rhs(s, f, lk, p), (0, h), y, args=(fs, locked), rtol=1e-12,
                      atol=1e-14).y[:, -1]
        if locked and not plant.locked[0]:          # unlocked at a substep end: restart from the block's state
            y = np.array([out["landing/upper_displacement"][0], out["landing/upper_velocity"][0],
                          out["landing/tyre_deflection"][0], plant.wheel_velocity[0]])
        assert out["landing/upper_displacement"][0] == pytest.approx(y[0], rel=1e-7, abs=1e-12)
        assert out["landing/tyre_deflection"][0] == pytest.approx(y[2], rel=1e-7, abs=1e-12)
    assert not plant.locked[0]


def test_energy_balance_closes(reference, coupled):
    for name, run in (("monolithic", reference), ("coupled", coupled)):
        e = energy_balance(run, DROP)
        print(f"{name}: kinetic lost + PE - lift work = {e['lhs'][-1]:.1f} J at lift-off = strut work "
              f"{e['strut_work'][-1]:.1f} J + tyre {e['tyre_energy'][-1]:.1f} J; residual {e['residual']:.1e}")
        assert e["residual"] < 0.01
        assert e["kinetic_lost"].max() > 0.5 * (473 + 4.7) * 2.43 ** 2 * 0.99


def test_jacobi_coupling_within_2_percent_at_recommended_h(reference):
    """The recommended exchange step is the largest of the ladder within 2 % on peak force and stroke."""
    print(f"reference (Radau, rtol 1e-9): {reference.summary}")
    passing = []
    for h in LADDER:
        err = errors(simulate_coupled(STRUT, DROP, h), reference)
        ok = all(np.isfinite(e) and abs(e) < 0.02 for e in err.values())
        print(f"h = {h:.0e} s: peak force {100 * err['peak_force_N']:+.3f} %, max stroke "
              f"{100 * err['max_stroke_m']:+.3f} % -> {'ok' if ok else 'fails'}")
        if ok:
            passing.append(h)
    assert passing and passing[0] == RECOMMENDED_H and passing == [h for h in LADDER if h <= RECOMMENDED_H]


def test_lst_preset_coupled_within_2_percent():
    ref = monolithic_reference(STRUT_PRESETS["lst"], DROP_PRESETS["lst"])
    err = errors(simulate_coupled(STRUT_PRESETS["lst"], DROP_PRESETS["lst"], RECOMMENDED_H), ref)
    print(f"LST: {ref.summary}; coupled errors {err}")
    assert all(abs(e) < 0.02 for e in err.values())


def advance(strut, plant, bus, h):
    """One step of the engine's schedule on ``bus``: both blocks advance over [t_k, t_k + h] with the samples of
    step k, then the samples of step k + 1 (the sampled outputs, then the strut force and the plant's acceleration)."""
    new = strut.step({t: bus[t] for t in OleoStrut.INPUTS}, h)
    new.update(plant.step({t: bus[t] for t in DropTest.INPUTS}, h))
    bus.update(new)
    bus.update(strut.output({t: bus[t] for t in OleoStrut.INPUTS}, h))
    bus.update(plant.output({t: bus[t] for t in DropTest.INPUTS}, h))


def run_batch(strut_params, drop_params, h):
    """Step the two blocks for a batch until every tyre left the ground: peak F_s, F_h and stroke."""
    strut, plant = OleoStrut(), DropTest()
    bus = strut.reset(strut_params)
    bus.update(plant.reset(drop_params, strut.n))
    bus["landing/yield_stress_cmd"] = np.zeros(strut.n)
    peak_f, peak_fh, max_x = (np.zeros(strut.n) for _ in range(3))
    while not plant.finished:
        advance(strut, plant, bus, h)
        on = bus["landing/tyre_contact"] > 0.0
        p1, p2 = strut.pressures
        peak_f = np.where(on, np.maximum(peak_f, bus["landing/strut_force"]), peak_f)
        peak_fh = np.where(on, np.maximum(peak_fh, (p2 - p1) * strut_params["a_2i"]), peak_fh)
        max_x = np.where(on, np.maximum(max_x, bus["landing/strut_displacement"]), max_x)
    return peak_f, peak_fh, max_x


def test_lower_bulk_modulus_lower_damping_force_larger_stroke():
    """Fig. 3-17 trend (thesis Sec. 3.6.5) with the orifice: compression keeps fluid from the valve."""
    betas = np.array([1.7e9, 1.0e9, 0.3e9])
    peak_f, peak_fh, max_x = run_batch({**STRUT, "beta": betas}, DROP, RECOMMENDED_H)
    for b, f, fh, x in zip(betas, peak_f, peak_fh, max_x):
        print(f"beta {b / 1e9:.1f} GPa: peak force {f / 1e3:.2f} kN, peak damping force {fh / 1e3:.2f} kN, "
              f"max stroke {1e3 * x:.1f} mm")
    assert np.all(np.diff(peak_fh) < 0.0) and np.all(np.diff(peak_f) < 0.0) and np.all(np.diff(max_x) > 0.0)
    single = simulate_coupled({**STRUT, "beta": 0.3e9}, DROP, RECOMMENDED_H).summary
    assert single["peak_force_N"] == pytest.approx(peak_f[-1], rel=1e-12)


def test_batch_elements_are_their_single_runs():
    """A batch of drops that lift off at different times: each element's histories end at its own lift-off and are
    its single run's exactly (the compiled loop runs until the last lifts off; the kernels advance each alone)."""
    c_d = np.array([0.45, 0.52, 0.6])
    batch = simulate_drops({**STRUT, "C_d": c_d}, DROP, RECOMMENDED_H)
    assert len({run.t.size for run in batch}) == 3
    for cd, run in zip(c_d, batch):
        one = simulate_coupled({**STRUT, "C_d": cd}, DROP, RECOMMENDED_H)
        assert run.summary == one.summary and run.series.keys() == one.series.keys()
        for name, values in one.series.items():
            np.testing.assert_array_equal(run.series[name], values, err_msg=name)
        assert run.series["tyre_contact"][-1] == 0.0 and np.all(run.series["tyre_contact"][:-1] == 1.0)


def test_first_stroke_ends_an_impact_that_tops_out_where_the_reference_does():
    """A very soft impact (284 kg, 1 m/s) tops out before its tyre lifts off: the reference ends it where the drop
    mass stops descending, and so does the engine with ``end = first_stroke``; run on to lift-off (the default
    ``end``), the drop goes on through the top-out to a lift-off about twice as late."""
    soft = {**DROP, "m_p": 284.0, "V_sink": 1.0}
    ref = monolithic_reference(STRUT, soft)
    first, through = (simulate_coupled(STRUT, {**soft, "end": end}, RECOMMENDED_H)
                      for end in ("first_stroke", "lift_off"))
    for key in ("peak_force_N", "max_stroke_m", "duration_s"):
        assert first.summary[key] == pytest.approx(ref.summary[key], rel=5e-3), key
    vp = first.series["upper_velocity"]
    assert vp[-1] < 0.0 <= vp[-2] and first.series["tyre_contact"][-1] == 1.0
    assert through.summary["duration_s"] > 2.0 * ref.summary["duration_s"]
    assert through.series["tyre_contact"][-1] == 0.0


def test_locked_until_critical_acceleration(reference, coupled):
    """Eq. 3-12 holds the strut at full extension until the deceleration reaches Eq. 3-13."""
    p = {**DROP, "g": 9.81}
    f0 = 9.5e5 * 13.85e-4                           # P_a0 a_2o
    t_d = reference.summary["unlock_s"]
    k = np.searchsorted(reference.t, t_d)
    z_d = reference.series["tyre_deflection"][k]
    assert locked_acceleration(z_d, p) == pytest.approx(critical_acceleration(f0, p), abs=1e-6)
    # the tyre force at t_d: (m_p + m_w) (F_s0 + L) / m_p - L
    assert reference.series["tyre_force"][k] == pytest.approx((473 + 4.7) * (f0 + 3120) / 473 - 3120, rel=1e-6)
    assert np.all(reference.series["strut_displacement"][:k] == 0.0)
    assert np.all(reference.series["strut_displacement"][k + 1:k + 50] > 0.0)
    x = coupled.series["strut_displacement"]
    before = coupled.t < t_d - RECOMMENDED_H
    assert np.all(x[before] == 0.0) and np.all(x[coupled.t > t_d + 2 * RECOMMENDED_H][:50] > 0.0)
    print(f"unlock at {1e3 * t_d:.3f} ms (reference), {1e3 * coupled.summary['unlock_s']:.3f} ms (blocks); "
          f"tyre force {reference.series['tyre_force'][k]:.0f} N")


def test_run_ends_at_lift_off(reference, coupled):
    contact = coupled.series["tyre_contact"]
    assert np.all(contact[:-1] == 1.0) and contact[-1] == 0.0
    z = coupled.series["tyre_deflection"]
    assert np.all(z[1:-1] > 0.0) and z[-1] < 0.0
    assert coupled.summary["duration_s"] == pytest.approx(reference.summary["duration_s"], rel=5e-3)
    assert reference.series["tyre_deflection"][-1] == pytest.approx(0.0, abs=1e-9)
    plant, strut = DropTest(), OleoStrut()          # beyond lift-off the blocks stay finite; the strut tops out
    bus = {**strut.reset(STRUT), **plant.reset(DROP), "landing/yield_stress_cmd": np.zeros(1)}
    steps = 0
    while not plant.finished:
        advance(strut, plant, bus, RECOMMENDED_H)
        steps += 1
    assert steps == coupled.t.size - 1
    for _ in range(1000):
        advance(strut, plant, bus, RECOMMENDED_H)
    assert plant.finished and bus["landing/tyre_contact"][0] == 0.0 and plant.locked[0]
    assert all(np.all(np.isfinite(v)) for v in bus.values())


def test_passive_i23_against_the_thesis(reference):
    """Sec. 3.6.1 / Fig. 3-10 (passive I-23, C_d = 0.52) and Sec. 3.6.2, 2.4 (Eq. 2-1).

    The thesis prints no numbers for the passive response; it states that C_d = 0.52 matches the
    measured duration and maximum deflection, that the simulated peak force is higher than the
    measured one and that the strut force turns negative where the tyre leaves the ground.  The
    MR valve was sized for [dP_max, Q_max] = [12.2 MPa, 2e-3 m^3/s] on the same impact.
    """
    s, ser = reference.summary, reference.series
    k_neg = np.argmax(ser["strut_force"] < 0.0)
    negative, ft_neg = reference.t[k_neg], ser["tyre_force"][k_neg]
    capacity = 170e-6 / 13.85e-4                   # gas volume / gas area: the strut's stroke limit
    rows = [
        ("peak strut force", f"{s['peak_force_N'] / 1e3:.2f} kN", "above the measured peak (Fig. 3-10)"),
        ("max stroke", f"{1e3 * s['max_stroke_m']:.1f} mm", f"matches test; < gas limit {1e3 * capacity:.0f} mm"),
        ("impact duration", f"{s['duration_s']:.3f} s", "matches test (Fig. 3-10)"),
        ("efficiency (Eq. 2-1)", f"{100 * s['efficiency']:.1f} %", "oleo-pneumatic up to 80 % (Fig. 2-9)"),
        ("valve dP_max", f"{s['dP_max_mpa']:.1f} MPa", "MR design target 12.2 MPa (Sec. 3.6.2)"),
        ("valve Q_max", f"{s['Q_max_m3s'] * 1e3:.2f} l/s", "MR design flow 2.0 l/s (Sec. 3.6.2)"),
        ("force < 0 at", f"{negative:.4f} s", f"~ lift-off (Sec. 3.6.1); ours lifts off at {s['duration_s']:.4f} s, "
                                               f"tyre force {ft_neg:.0f} N at the sign change"),
        ("strut unlocks at", f"{1e3 * s['unlock_s']:.2f} ms", "Eq. 3-13"),
    ]
    print("\npassive I-23 worst case: ours | thesis")
    for name, ours, thesis in rows:
        print(f"  {name:22s} {ours:>12s} | {thesis}")
    assert 0.05 < s["max_stroke_m"] < capacity
    assert 0.7 < s["dP_max_mpa"] / 12.2 < 1.3 and 0.6 < s["Q_max_m3s"] / 2e-3 < 1.2
    assert negative < s["duration_s"] and ft_neg < 0.01 * np.max(ser["tyre_force"])
    assert 0.6 < s["efficiency"] < 0.9


@dataclass(frozen=True)
class BinghamSlit:
    """Linear Bingham valve with only the two protocol methods (an MR-valve stand-in)."""

    R: float = 3.1e9
    k: float = 110.0                                # yield pressure per unit yield stress

    def flow(self, dP, tau_y):
        return np.sign(dP) * np.maximum(np.abs(dP) - self.k * np.asarray(tau_y), 0.0) / self.R

    def pressure_drop(self, Q, tau_y):
        return np.sign(Q) * (self.k * np.asarray(tau_y) + self.R * np.abs(Q))


def test_plugging_valve_needs_a_shorter_exchange_step(monkeypatch):
    """A valve with a plug (MR, tau_y = 55 kPa) leaves the oil column undamped; the held-force exchange
    then adds energy at a rate ~ omega^2 h / 4, so such valves need h ~ 2e-5 s, not the orifice's 2e-4 s."""
    monkeypatch.setitem(FLOW_ELEMENTS, "orifice", lambda p: BinghamSlit())
    ref = monolithic_reference(STRUT, DROP, tau_y=55e3)
    err = {h: errors(simulate_coupled(STRUT, DROP, h, tau_y=55e3), ref) for h in (RECOMMENDED_H, 2e-5)}
    print(f"Bingham valve, 55 kPa: reference {ref.summary}")
    for h, e in err.items():
        print(f"  h = {h:.0e} s: peak force {100 * e['peak_force_N']:+.2f} %, stroke {100 * e['max_stroke_m']:+.2f} %")
    assert all(abs(e) < 0.02 for e in err[2e-5].values())
    assert abs(err[RECOMMENDED_H]["peak_force_N"]) > 0.02


@pytest.mark.parametrize("name", sorted(DROP_PRESETS))
def test_presets_load(name):
    plant = DropTest()
    out = plant.reset(DROP_PRESETS[name])
    assert set(out) == set(DropTest.OUTPUTS)
    assert out["landing/upper_velocity"][0] == DROP_PRESETS[name]["V_sink"]
    assert out["landing/tyre_contact"][0] == 1.0 and plant.locked[0] and not plant.finished


@pytest.mark.parametrize("bad", [{"m_p": -1.0}, {"r": 0.5}, {"V_sink": np.nan}, {"n_sub": 0}, {"lift": 1.0}])
def test_bad_params_raise(bad):
    with pytest.raises(ParameterError):
        DropTest().reset({**DROP, **bad})
    with pytest.raises(ParameterError):
        monolithic_reference(STRUT, {**DROP, **bad})


def test_coupled_run_is_one_configuration():
    with pytest.raises(ParameterError):
        simulate_coupled({**STRUT, "beta": np.array([1e9, 2e9])}, DROP, RECOMMENDED_H)
