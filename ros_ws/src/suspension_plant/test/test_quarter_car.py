"""The quarter car (Table 5-2) against its equations, integrated independently by scipy."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mr_core.block import ParameterError
from suspension_plant.quarter_car import QuarterCar

P = dict(M_c=300.0, M_w=35.0, K=20000.0, K_w=200000.0, C_w=80.0)


def rhs(t, x, F, z0, v):
    xc, vc, xw, vw = x
    zr = z0 + v * t
    ac = (-P["K"] * (xc - xw) - F) / P["M_c"]
    aw = (P["K"] * (xc - xw) + F - P["K_w"] * (xw - zr) - P["C_w"] * (vw - v)) / P["M_w"]
    return [vc, ac, vw, aw]


def test_exact_step_matches_ode_with_held_force():
    plant = QuarterCar()
    plant.reset(P)
    rng = np.random.default_rng(3)
    x = np.zeros(4)
    h = 1e-3
    for _ in range(50):
        F, z0, v = rng.normal(0, 500), rng.normal(0, 0.01), rng.normal(0, 0.1)
        u = {"road/displacement": np.array([z0]), "road/velocity": np.array([v]), "damper/force": np.array([F])}
        now = plant.output(u, h)  # direct-feedthrough: the acceleration at t_k with the force of t_k
        assert now["plant/body_acceleration"][0] == pytest.approx(rhs(0.0, x, F, z0, v)[1], rel=1e-7, abs=1e-9)
        assert now["plant/tyre_force"][0] == pytest.approx(P["K_w"] * (z0 - x[2]) + P["C_w"] * (v - x[3]),
                                                           rel=1e-6, abs=1e-6)
        out = plant.step(u, h)
        x = solve_ivp(rhs, (0, h), x, args=(F, z0, v), rtol=1e-12, atol=1e-15, method="DOP853").y[:, -1]
        np.testing.assert_allclose([v[0] for v in plant.state.values()], x, rtol=1e-7, atol=1e-12)
        assert out["plant/body_velocity"][0] == pytest.approx(x[1], rel=1e-7, abs=1e-12)
        assert out["damper/velocity"][0] == pytest.approx(x[1] - x[3], rel=1e-7, abs=1e-12)
        assert out["plant/suspension_travel"][0] == pytest.approx(x[0] - x[2], rel=1e-7, abs=1e-12)


def test_natural_frequencies_of_table_5_2():
    plant = QuarterCar()
    plant.reset(P)
    eig = np.linalg.eigvals(plant._M[0, :4, :4])
    f = np.sort(np.abs(eig.imag)) / (2 * np.pi)
    print("body and wheel-hop frequencies [Hz]:", f[::2])
    assert f[0] == pytest.approx(1.24, abs=0.05)  # body mode
    assert f[2] == pytest.approx(12.6, abs=0.3)  # wheel hop


def test_static_force_balance():
    plant = QuarterCar()
    plant.reset(P)
    u = {"road/displacement": np.array([0.0]), "road/velocity": np.array([0.0]), "damper/force": np.array([100.0])}
    travel = [plant.step(u, 1e-3)["plant/suspension_travel"][0] for _ in range(20000)]
    # undamped body mode: on average the spring carries the damper's constant force, K (x_c - x_w) = -F
    assert np.mean(travel[10000:]) == pytest.approx(-100.0 / P["K"], rel=0.02)


def test_batch_matches_single():
    masses = np.array([250.0, 300.0, 400.0])
    batch = QuarterCar()
    batch.reset({"M_c": masses})
    singles = [QuarterCar() for _ in masses]
    for s, m in zip(singles, masses):
        s.reset({"M_c": m})
    u = {"road/displacement": np.array([0.01]), "road/velocity": np.array([0.2]), "damper/force": np.array([50.0])}
    for _ in range(10):
        ob = batch.exchange(u, 1e-3)
        os_ = [s.exchange(u, 1e-3) for s in singles]
    np.testing.assert_allclose(ob["plant/body_acceleration"], [o["plant/body_acceleration"][0] for o in os_],
                               rtol=1e-13)


@pytest.mark.parametrize("bad", [{"M_c": -300.0}, {"M_w": 0.0}, {"K": float("nan")}, {"C_w": "x"}, {"mass": 1}])
def test_bad_parameters(bad):
    with pytest.raises(ParameterError, match="allowed|known"):
        QuarterCar().reset(bad)


def test_sec_6_4_car_frequencies_and_damping_ratios():
    """Sec. 6.4: sprung-mass frequency 1.6 Hz, D = 1-5 kNs/m giving damping ratios 0.2-1, wheel hop 11.5 Hz."""
    from suspension_plant.quarter_car import QuarterCarCh6

    plant = QuarterCarCh6()
    plant.reset()
    p = plant.params
    assert np.sqrt(p["K"] / p["M_c"]) / (2 * np.pi) == pytest.approx(1.6, abs=0.02)
    for D, zeta in ((1000.0, 0.2), (5000.0, 1.0)):
        assert D / (2 * np.sqrt(p["K"] * p["M_c"])) == pytest.approx(zeta, rel=0.02)
    eig = np.linalg.eigvals(plant._M[0, :4, :4])
    f = np.sort(np.abs(eig.imag)) / (2 * np.pi)
    assert f[2] == pytest.approx(11.5, abs=0.05)  # wheel hop (coupled, with the tyre damping)
    assert 1.4 < f[0] < 1.6  # body mode with the tyre in series
