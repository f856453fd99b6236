"""The scipy model of bench/bench_solve_ivp.py is the engine's physics (else its speed-up compares apples and pears)."""

import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "bench"))

import bench_solve_ivp  # noqa: E402


@pytest.fixture()
def short(monkeypatch):
    monkeypatch.setattr(bench_solve_ivp, "DURATION", 5.0)


def test_continuous_ode_matches_the_engine_at_a_fine_exchange_step(short):
    """At h = 0.25 ms the sampled-data graph is within 1 % of the continuous model (docs/performance.md);
    the hand-written ODE must reproduce the engine's metrics to that order on the same road."""
    from mr_sim.engine import simulate

    scenario, p, z, vz = bench_solve_ivp._problem(bench_solve_ivp.FINE_H)
    ode, _, _ = bench_solve_ivp._solve("RK45", 1e-5, p, z, vz, scenario.h)
    engine = simulate(scenario, keep=None).metrics
    for key, value in ode.items():
        assert engine[key] == pytest.approx(value, rel=0.02), key


def test_exchange_delay_grows_the_difference(short):
    """The 1 ms sampled-data model lies further from the continuous one than the 0.25 ms model does."""
    from mr_sim.engine import simulate

    errors = []
    for h in (1e-3, bench_solve_ivp.FINE_H):
        scenario, p, z, vz = bench_solve_ivp._problem(h)
        ode, _, _ = bench_solve_ivp._solve("RK45", 1e-5, p, z, vz, h)
        errors.append(bench_solve_ivp._error(simulate(scenario, keep=None).metrics, ode))
    assert errors[0] > 2 * errors[1]
