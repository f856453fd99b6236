"""Control laws of thesis Secs. 5.5.1 and 5.6.2 (passive, open loop, on/off (modified) skyhook)."""

import numpy as np
import pytest

from mr_controllers.controller import Controller
from mr_core.block import ParameterError


def run(params, v_c, v_w):
    c = Controller()
    c.reset(params)
    v_c, v_w = np.asarray(v_c, float), np.asarray(v_w, float)
    return c.step({"plant/body_velocity": v_c, "plant/wheel_velocity": v_w, "damper/velocity": v_c - v_w,
                   "damper/force": np.zeros_like(v_c)}, 1e-3)["damper/current_cmd"]


def test_onoff_skyhook_eqs_5_3_5_4():
    # x_m' (x_m' - x_b') > 0 -> I_max, else 0
    v_c = [0.2, 0.2, -0.2, -0.2, 0.0, 0.1]
    v_w = [0.1, 0.3, -0.1, -0.3, 0.1, 0.1]
    got = run({"strategy": "onoff_skyhook", "I_max": 0.5}, v_c, v_w)
    np.testing.assert_array_equal(got, [0.5, 0.0, 0.5, 0.0, 0.0, 0.0])


def test_onoff_modified_skyhook_eqs_5_9_5_10():
    v_c, v_w = np.array([0.1, -0.1, 0.1]), np.array([0.3, -0.3, -0.1])
    v_rel = v_c - v_w
    for alpha in (0.0, 0.25, 0.6, 1.0):
        s = alpha * v_rel + (1 - alpha) * v_c
        expected = np.where(s * v_rel > 0, 0.08, 0.0)
        np.testing.assert_array_equal(run({"strategy": "onoff_skyhook", "I_max": 0.08, "alpha": alpha}, v_c, v_w),
                                      expected)
    # alpha = 1 is a viscous demand: always dissipative when moving
    assert np.all(run({"strategy": "onoff_skyhook", "I_max": 1.0, "alpha": 1.0}, v_c, v_w) == 1.0)


def test_passive_and_open_loop():
    assert np.all(run({"strategy": "passive"}, [0.3], [0.1]) == 0.0)
    assert np.all(run({"strategy": "open_loop", "I_ol": 1.2}, [0.3, -1], [0.1, 1]) == 1.2)
    c = Controller()
    assert c.reset({"strategy": "open_loop", "I_ol": 0.7})["damper/current_cmd"][0] == 0.7  # initial token


def test_gains_change_while_running():
    c = Controller()
    c.reset({"strategy": "onoff_skyhook", "I_max": 0.1})
    u = {"plant/body_velocity": np.array([0.2]), "plant/wheel_velocity": np.array([0.0]),
         "damper/velocity": np.array([0.2]), "damper/force": np.array([0.0])}
    assert c.step(u, 1e-3)["damper/current_cmd"][0] == 0.1
    c.set_runtime_params({"I_max": 0.9, "strategy": "open_loop", "I_ol": 0.3})
    assert c.step(u, 1e-3)["damper/current_cmd"][0] == 0.3
    with pytest.raises(ParameterError, match="alpha"):
        c.set_runtime_params({"I_max": 0.5, "alpha": 2.0})
    assert c.params["I_max"] == 0.9  # refused change is not half-applied


@pytest.mark.parametrize("bad", [{"alpha": 1.5}, {"alpha": -0.1}, {"I_max": 2.5}, {"strategy": "fuzzy"}])
def test_bad_parameters(bad):
    with pytest.raises(ParameterError, match="allowed"):
        Controller().reset(bad)


@pytest.mark.parametrize("strategy", ["onoff_skyhook", "linearised_modified_skyhook", "fully_active_skyhook",
                                      "open_loop"])
def test_sensor_fault_commands_the_fallback_current(strategy):
    """Where the estimator reports a fault (estimator/sensor_fault > 0) the law is not used: fallback_current, no
    force demand; the compiled law does the same."""
    from mr_core import kernels

    c = Controller()
    c.reset({"strategy": strategy, "I_max": 1.0, "I_ol": 0.7, "fallback_current": 0.25, "alpha": 0.3}, batch=4)
    inputs = {"plant/body_velocity": np.array([0.3, 0.3, -0.2, 0.1]), "plant/wheel_velocity": np.zeros(4),
              "damper/velocity": np.array([0.2, 0.2, 0.4, -0.1]), "damper/force": np.full(4, 100.0),
              "estimator/sensor_fault": np.array([0.0, 1.0, 2.0, 3.0])}
    out = c.step(inputs, 1e-3)
    healthy = Controller()
    healthy.reset({"strategy": strategy, "I_max": 1.0, "I_ol": 0.7, "alpha": 0.3}, batch=4)
    ref = healthy.step({k: v for k, v in inputs.items() if k != "estimator/sensor_fault"}, 1e-3)  # optional input
    assert out["damper/current_cmd"][0] == ref["damper/current_cmd"][0]
    np.testing.assert_array_equal(out["damper/current_cmd"][1:], 0.25)
    np.testing.assert_array_equal(out["damper/force_demand"][1:], 0.0)
    if kernels.ENABLED:
        k = c.kernel(1e-3)
        ins = tuple(np.ascontiguousarray(inputs[t], dtype=float) for t in Controller.INPUTS)
        outs = tuple(np.zeros(4) for _ in Controller.OUTPUTS)
        k.fn.compiled(k.state, ins, outs, 1e-3)
        np.testing.assert_array_equal(outs[0], out["damper/current_cmd"])
        np.testing.assert_array_equal(outs[1], out["damper/force_demand"])
