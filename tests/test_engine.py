"""The offline engine: deterministic, batch-consistent, and wired like the graph."""

import numpy as np
import pytest

from mr_bringup.scenario import load_scenario
from mr_sim.engine import simulate


@pytest.fixture(scope="module")
def onoff():
    return load_scenario("quarter_car_onoff", duration=3.0)


def test_deterministic(onoff):
    a, b = simulate(onoff, keep=None), simulate(onoff, keep=None)
    assert a.metrics == b.metrics


def test_batch_equals_single_runs(onoff):
    gains = np.array([0.0, 0.08, 0.5])
    batch = simulate(onoff, batch={"controller": {"I_max": gains}}, keep=["damper/force"])
    for i, g in enumerate(gains):
        sc = load_scenario("quarter_car_onoff", duration=3.0)
        sc.nodes["controller"].params["I_max"] = float(g)
        single = simulate(sc, keep=["damper/force"])
        np.testing.assert_allclose(batch.series["damper/force"][:, i], single.series["damper/force"], rtol=1e-12,
                                   atol=1e-9)
        assert batch.metrics["rms_body_acc"][i] == pytest.approx(single.metrics["rms_body_acc"], rel=1e-10)


def test_jacobi_schedule(onoff):
    res = simulate(onoff)
    s = res.series
    # initial tokens at t0: everything at rest, no current yet
    assert s["damper/force"][0] == 0.0 and s["damper/current_cmd"][0] == 0.0
    # the controller's command k+1 is the on/off law applied to the plant's sample k
    v_c, v_rel = s["plant/body_velocity"], s["damper/velocity"]
    law = np.where(v_c * v_rel > 0, 0.08, 0.0)
    np.testing.assert_array_equal(s["damper/current_cmd"][1:], law[:-1])
    assert s["/clock"][-1] == pytest.approx(3.0)


def test_onoff_differs_from_passive():
    passive = simulate(load_scenario("quarter_car_passive", duration=10.0), keep=None).metrics
    onoff = simulate(load_scenario("quarter_car_onoff", duration=10.0), keep=None).metrics
    print({k: (passive[k], onoff[k]) for k in passive})
    assert 0.2 < passive["rms_body_acc"] < 2.0  # a motorway at 70 mph: fractions of a m/s^2
    assert onoff["rms_body_acc"] != passive["rms_body_acc"]
