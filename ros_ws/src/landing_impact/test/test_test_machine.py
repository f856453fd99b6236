"""The Instron test machine: its programmes (rate = d stroke / dt), its envelope and its load-cell trip."""

import numpy as np
import pytest

from landing_impact.test_machine import FORCE_LIMIT, TestMachine, programme, ramp_profile
from mr_core.block import ParameterError

PROGRAMMES = [
    dict(programme="velocity_step", velocity=0.1, travel=0.04),
    dict(programme="velocity_step", velocity=0.4, travel=0.002),          # too short to reach 0.4 m/s
    dict(programme="stationary", velocity=0.02, travel=0.01, increment=0.002, dwell=0.1),
    dict(programme="sine", amplitude=0.025, frequency=0.5, cycles=2.0),
    dict(programme="half_sine", amplitude=0.025, frequency=3.0),
]


@pytest.mark.parametrize("prog", PROGRAMMES, ids=lambda p: p["programme"])
def test_rate_is_the_derivative_of_the_stroke(prog):
    machine = TestMachine()
    machine.reset(prog, 1)
    t = np.linspace(0.0, 5.0, 500001)
    x, v, _ = programme(prog["programme"], t[:, None], machine._p)
    x, v = x[:, 0], v[:, 0]
    assert np.max(np.abs(np.cumsum(v[:-1] + v[1:]) * 0.5 * (t[1] - t[0]) - x[1:])) < 1e-6   # x = integral of v
    assert x[0] == 0.0 and v[0] == 0.0 and np.all(x >= -1e-15)


def test_velocity_step_reaches_its_rate_and_travel():
    x, v = ramp_profile(np.linspace(0, 1, 100001), 0.05, 0.1, 0.04, 20.0)
    assert np.max(v) == pytest.approx(0.1) and x[-1] == pytest.approx(0.04)
    assert np.mean(np.isclose(v, 0.1)) > 0.35                  # constant velocity for 0.395 of the 1 s


def test_current_step_and_stationary_increments():
    machine = TestMachine()
    machine.reset(dict(programme="velocity_step", current=0.5, current_2=2.0, t_switch=0.3), 1)
    _, _, i = programme("velocity_step", np.array([[0.2999], [0.3]]), machine._p)
    assert i[:, 0].tolist() == [0.5, 2.0]
    prog = dict(programme="stationary", velocity=0.02, travel=0.01, increment=0.002, dwell=0.5)
    machine.reset(prog, 1)
    t = np.arange(0.0, 5.0, 1e-3)[:, None]
    x, v, _ = programme("stationary", t, machine._p)
    rest = np.isclose(v[:, 0], 0.0)
    levels = np.unique(np.round(x[rest, 0], 9))
    assert levels.tolist() == pytest.approx([0.0, 0.002, 0.004, 0.006, 0.008, 0.01])


@pytest.mark.parametrize("prog, message", [
    (dict(programme="sine", amplitude=0.025, frequency=8.0), "at most 1 m/s"),
    (dict(programme="velocity_step", travel=0.06), "travel"),
])
def test_programmes_beyond_the_envelope_are_refused(prog, message):
    with pytest.raises(ParameterError, match=message):
        TestMachine().reset(prog, 1)


def test_block_outputs_the_programme_at_each_step_end():
    machine = TestMachine()
    prog = dict(programme="half_sine", amplitude=0.025, frequency=3.0, t_start=0.01)
    out0 = machine.reset(prog, 2)
    h = 1e-4
    assert out0["landing/strut_displacement"].tolist() == [0.0, 0.0]
    for _ in range(5000):
        out = machine.step({"landing/strut_force": np.full(2, 600.0)}, h)
    x, v, i = programme("half_sine", np.array([[5000 * h]]), machine._p)
    assert out["landing/strut_displacement"] == pytest.approx(np.full(2, x[0, 0]), abs=1e-15)
    assert out["landing/strut_velocity"] == pytest.approx(np.full(2, v[0, 0]), abs=1e-15)


def test_load_cell_trip_holds_the_position_and_ends_the_run():
    machine = TestMachine()
    machine.reset(dict(programme="velocity_step", velocity=0.1, travel=0.04, current=1.0, t_start=0.0), 1)
    h = 1e-3
    for _ in range(100):
        out = machine.step({"landing/strut_force": np.array([1e3])}, h)
    assert not machine.finished
    held = machine.step({"landing/strut_force": np.array([FORCE_LIMIT * 1.01])}, h)
    assert machine.finished and machine.tripped_at == pytest.approx(0.1)
    assert held["landing/strut_velocity"][0] == 0.0 and held["landing/current_cmd"][0] == 0.0
    assert held["landing/strut_displacement"][0] == pytest.approx(out["landing/strut_displacement"][0])
