"""Tests of the integer-sample delay lines and the controller's virtual sensors (thesis Sec. 6.3.2, Fig. 6-6)."""

import numpy as np
import pytest

from mr_controllers.controller import SENSED, Controller
from mr_controllers.delay_line import DelayLine, delay_samples
from mr_core.block import ParameterError

H = 1e-3
STEPS = 50
TOPICS = ("plant/body_velocity", "plant/wheel_velocity", "damper/velocity", "damper/force")


# ----------------------------------------------------------------------------------------------------------------------
# DelayLine
# ----------------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("d", [1, 2, 3, 6, 11])
def test_delay_line_delays_by_exactly_d_samples(d):
    u = np.random.default_rng(d).normal(size=(40, 1))
    initial = np.array([7.5])
    line = DelayLine(d, initial)
    out = np.array([line(uk) for uk in u])
    np.testing.assert_array_equal(out[:d], np.full((d, 1), 7.5))
    np.testing.assert_array_equal(out[d:], u[:-d])


def test_delay_line_zero_passes_through():
    line = DelayLine(0, np.array([3.0]))
    u = np.random.default_rng(0).normal(size=(10, 1))
    np.testing.assert_array_equal(np.array([line(uk) for uk in u]), u)


@pytest.mark.parametrize("d", [0, 1, 4])
def test_delay_line_batched(d):
    rng = np.random.default_rng(10 + d)
    u = rng.normal(size=(30, 3))
    initial = np.array([1.0, -2.0, 3.0])
    line = DelayLine(d, initial)
    out = np.array([line(uk) for uk in u])
    expected = np.concatenate([np.tile(initial, (d, 1)), u[:len(u) - d]])
    np.testing.assert_array_equal(out, expected)


def test_delay_line_does_not_alias_its_inputs_or_outputs():
    line = DelayLine(2, np.zeros(2))
    u = np.array([1.0, 2.0])
    line(u)
    u[:] = 99.0  # the caller reuses its buffer
    first = line(np.array([3.0, 4.0]))
    np.testing.assert_array_equal(first, [0.0, 0.0])
    first[:] = -1.0  # the caller scribbles on the output
    np.testing.assert_array_equal(line(np.array([5.0, 6.0])), [1.0, 2.0])
    np.testing.assert_array_equal(line(np.array([7.0, 8.0])), [3.0, 4.0])


# ----------------------------------------------------------------------------------------------------------------------
# delay_samples
# ----------------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("delay, h, expected", [(0.006, 1e-3, 6), (0.0, 1e-3, 0), (0.003, 1e-3, 3), (0.001, 1e-3, 1),
                                                (0.006, 5e-4, 12), (0.1, 1e-3, 100), (0.007, 1e-3, 7)])
def test_delay_samples(delay, h, expected):
    assert delay_samples(delay, h, "sensor_delay_s") == expected


@pytest.mark.parametrize("delay, h, name", [(0.0065, 1e-3, "sensor_delay_s"), (0.0004, 1e-3, "command_delay_s"),
                                            (0.0061, 1e-3, "sensor_delay_s"), (0.003, 2e-3, "command_delay_s")])
def test_delay_samples_rejects_fractions_of_a_step(delay, h, name):
    with pytest.raises(ParameterError) as info:
        delay_samples(delay, h, name)
    msg = str(info.value)
    assert f"'{name}'" in msg and str(delay) in msg
    assert "whole multiple of the exchange step" in msg and f"h = {h}" in msg


def test_controller_rejects_a_fractional_delay_on_its_first_step():
    c = Controller()
    c.reset({"strategy": "onoff_skyhook", "sensor_delay_s": 0.0065})
    with pytest.raises(ParameterError, match="sensor_delay_s.*whole multiple"):
        c.step({t: np.zeros(1) for t in TOPICS}, H)


# ----------------------------------------------------------------------------------------------------------------------
# Controller virtual sensors
# ----------------------------------------------------------------------------------------------------------------------
def random_inputs(seed: int, n: int = 1) -> list[dict]:
    rng = np.random.default_rng(seed)
    v_c = rng.normal(0.0, 0.2, (STEPS, n))
    v_w = rng.normal(0.0, 0.3, (STEPS, n))
    v_rel = v_c - v_w + rng.normal(0.0, 0.01, (STEPS, n))  # measured, not exactly v_c - v_w
    force = rng.normal(0.0, 600.0, (STEPS, n))
    return [{"plant/body_velocity": v_c[k], "plant/wheel_velocity": v_w[k], "damper/velocity": v_rel[k],
             "damper/force": force[k]} for k in range(STEPS)]


def run(params, inputs) -> tuple[dict, dict]:
    c = Controller()
    t0 = c.reset(params)
    outs = [c.step({t: u[t].copy() for t in TOPICS}, H) for u in inputs]
    return t0, {t: np.array([o[t] for o in outs]) for t in Controller.OUTPUTS}


def delayed(inputs, topics, d) -> list[dict]:
    """The input sequence with ``topics`` delayed by ``d`` steps, holding their first sample before that."""
    return [{t: (inputs[max(k - d, 0)][t] if t in topics else u[t]) for t in u} for k, u in enumerate(inputs)]


@pytest.mark.parametrize("n", [1, 3])
def test_sensor_delay_delays_the_velocities_not_the_force(n):
    params = {"strategy": "linearised_skyhook", "D": 2500.0, "I_max": 2.0}
    inputs = random_inputs(5, n)
    _, with_delay = run({**params, "sensor_delay_s": 0.003}, inputs)
    _, reference = run(params, delayed(inputs, SENSED, 3))
    assert set(SENSED) == {"plant/body_velocity", "plant/wheel_velocity", "damper/velocity"}
    for t in Controller.OUTPUTS:
        np.testing.assert_array_equal(with_delay[t], reference[t], err_msg=t)
    # the force enters undelayed: delaying it too gives a different current
    _, all_delayed = run(params, delayed(inputs, set(TOPICS), 3))
    assert np.any(all_delayed["damper/current_cmd"] != with_delay["damper/current_cmd"])
    # and the delay matters at all
    _, undelayed = run(params, inputs)
    assert np.any(undelayed["damper/current_cmd"] != with_delay["damper/current_cmd"])
    assert np.count_nonzero(with_delay["damper/current_cmd"]) > 10  # the law is active on this input


def test_command_delay_shifts_the_current_demand():
    params = {"strategy": "onoff_skyhook", "I_max": 0.8}
    inputs = random_inputs(9)
    t0, with_delay = run({**params, "command_delay_s": 0.003}, inputs)
    _, undelayed = run(params, inputs)
    current = with_delay["damper/current_cmd"][:, 0]
    np.testing.assert_array_equal(current[:3], np.full(3, t0["damper/current_cmd"][0]))
    np.testing.assert_array_equal(current[:3], 0.0)
    np.testing.assert_array_equal(current[3:], undelayed["damper/current_cmd"][:-3, 0])
    assert 5 < np.count_nonzero(current == 0.8) < STEPS - 5
    np.testing.assert_array_equal(with_delay["damper/force_demand"], 0.0)


def test_command_delay_shifts_the_force_demand_with_initial_tokens_first():
    params = {"strategy": "linearised_skyhook", "D": 2000.0}
    inputs = random_inputs(11, 2)
    t0, with_delay = run({**params, "command_delay_s": 0.004}, inputs)
    _, undelayed = run(params, inputs)
    for t in Controller.OUTPUTS:
        np.testing.assert_array_equal(with_delay[t][:4], np.broadcast_to(t0[t], (4, 2)), err_msg=t)
        np.testing.assert_array_equal(with_delay[t][4:], undelayed[t][:-4], err_msg=t)


def test_command_delay_of_open_loop_starts_from_i_ol():
    _, out = run({"strategy": "open_loop", "I_ol": 0.7, "command_delay_s": 0.002}, random_inputs(1))
    np.testing.assert_array_equal(out["damper/current_cmd"][:, 0], 0.7)


def test_both_delays_compose():
    params = {"strategy": "linearised_skyhook", "D": 3000.0}
    inputs = random_inputs(21)
    t0, both = run({**params, "sensor_delay_s": 0.002, "command_delay_s": 0.003}, inputs)
    _, reference = run(params, delayed(inputs, SENSED, 2))
    for t in Controller.OUTPUTS:
        np.testing.assert_array_equal(both[t][:3], np.tile(t0[t], (3, 1)))
        np.testing.assert_array_equal(both[t][3:], reference[t][:-3])


def test_zero_delays_are_the_plain_law():
    params = {"strategy": "linearised_skyhook", "D": 3000.0}
    inputs = random_inputs(2)
    _, plain = run(params, inputs)
    _, zero = run({**params, "sensor_delay_s": 0.0, "command_delay_s": 0.0}, inputs)
    for t in Controller.OUTPUTS:
        np.testing.assert_array_equal(zero[t], plain[t])


def test_reset_restarts_the_delay_lines():
    params = {"strategy": "onoff_skyhook", "I_max": 1.0, "command_delay_s": 0.003}
    inputs = random_inputs(4)
    c = Controller()
    c.reset(params)
    first = [c.step(u, H)["damper/current_cmd"].copy() for u in inputs]
    c.reset(params)
    again = [c.step(u, H)["damper/current_cmd"].copy() for u in inputs]
    np.testing.assert_array_equal(np.array(first), np.array(again))
    np.testing.assert_array_equal(np.array(again)[:3], 0.0)
