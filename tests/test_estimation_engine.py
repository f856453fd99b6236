"""The estimators on the passive quarter car with the real sensor block, offline (issue 19): the Kalman filter recovers
the body velocity within 12 % RMS and better than the filtered integration (within 40 %); the compiled loop equals
the numpy loop on the estimation graph."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mr_bringup.scenario import load_scenario
from mr_sim.engine import simulate

DURATION = 20.0
SETTLE_S = 5.0  # the estimators' start-up (docs/estimation.md)
PAIRS = {"body": ("plant/body_velocity", "estimator/body_velocity"),
         "wheel": ("plant/wheel_velocity", "estimator/wheel_velocity"),
         "damper": ("damper/velocity", "estimator/damper_velocity")}


def passive(estimator: str, duration: float = DURATION):
    sc = load_scenario("quarter_car_passive_kalman", duration=duration)
    return replace(sc, nodes={**sc.nodes, "estimator": replace(sc.nodes["estimator"], model=estimator)})


def rms_error_pct(series: dict, h: float) -> dict:
    k0 = int(SETTLE_S / h)
    return {name: 100.0 * np.sqrt(np.mean((series[e][k0:] - series[t][k0:]) ** 2) / np.mean(series[t][k0:] ** 2))
            for name, (t, e) in PAIRS.items()}


@pytest.fixture(scope="module")
def errors():
    out = {}
    for estimator in ("kalman", "filtered_integration"):
        res = simulate(passive(estimator), keep=[t for pair in PAIRS.values() for t in pair])
        assert res.backend == "compiled"
        out[estimator] = rms_error_pct(res.series, res.h)
    print(out)
    return out


def test_kalman_recovers_the_body_velocity_within_12_pct(errors):
    assert errors["kalman"]["body"] < 12.0
    assert max(errors["kalman"].values()) < 15.0


def test_filtered_integration_within_40_pct_and_worse_than_kalman(errors):
    assert errors["filtered_integration"]["body"] < 40.0
    for name in PAIRS:
        assert errors["kalman"][name] < errors["filtered_integration"][name], name


@pytest.mark.parametrize("estimator", ["kalman", "filtered_integration"])
def test_compiled_loop_equals_numpy_loop(estimator):
    sc = load_scenario("quarter_car_onoff_kalman", duration=3.0)
    sc = replace(sc, nodes={**sc.nodes, "estimator": replace(sc.nodes["estimator"], model=estimator)})
    if estimator == "kalman":
        sc = sc.with_params("estimator", start_s=1.0)
    a, b = simulate(sc, backend="numpy"), simulate(sc)
    assert (a.backend, b.backend) == ("numpy", "compiled")
    for key, value in a.metrics.items():
        assert b.metrics[key] == pytest.approx(value, rel=1e-9), key
    for t in ("sensors/body_imu", "estimator/body_velocity", "estimator/sensor_fault"):
        np.testing.assert_allclose(b.series[t], a.series[t], rtol=0, atol=1e-9 * max(1.0, np.abs(a.series[t]).max()))
