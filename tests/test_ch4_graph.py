"""Each Ch. 4 programme runs as a ROS graph (test machine, valve field, strut, recorder) and offline, alike.

A short run of every scenario of the family, lockstep graph against ``mrs sim``: every metric (peak force and
stroke, peak pressures, mean and peak valve pressure drop) to 1e-9, and the graph's bag carries the strut's
two pressures and the current on the contract topics.
"""

import numpy as np
import pytest

from mrs_testing.graph_util import mrs_json, needs_install

pytestmark = [needs_install, pytest.mark.graph]

#: scenario -> a duration covering the start of its motion (about 300-800 exchange steps)
SHORT = {"ch4_velocity_step": "0.06", "ch4_current_step": "0.03", "ch4_stationary": "0.3",
         "ch4_sine_25mm": "0.05", "ch4_sine_10mm": "0.05", "ch4_half_sine": "0.06"}


@pytest.mark.timeout(600)
@pytest.mark.parametrize("scenario", sorted(SHORT))
def test_programme_graph_equals_engine(scenario, tmp_path):
    from mr_analysis.bags import read_bag
    from mr_analysis.landing import landing_metrics
    from mr_bringup.runner import claim_domain_id
    from mr_bringup.scenario import load_scenario
    from mr_sim.engine import simulate

    domain, lock = claim_domain_id()
    try:
        graph = mrs_json(["run", scenario, "--bag", str(tmp_path / "graph"), "--no-plots", "--duration",
                          SHORT[scenario]], domain, timeout=300)
    finally:
        lock.close()
    sc = load_scenario(scenario, mode="lockstep", duration=float(SHORT[scenario]))
    offline = simulate(sc)
    series = {t: np.ravel(v) for t, v in offline.series.items()}
    assert graph["steps"] == sc.steps > 250
    metrics = landing_metrics(series, sc.h)
    assert {"peak_pressure_fluid_Pa", "peak_pressure_gas_Pa", "mean_pressure_drop_Pa"} <= set(metrics)
    for key, value in metrics.items():
        assert graph["metrics"][key] == pytest.approx(value, rel=1e-9, abs=0.0), key
    data = read_bag(tmp_path / "graph")
    for topic in ("landing/pressure_fluid", "landing/pressure_gas", "landing/current_cmd", "landing/strut_force",
                  "landing/yield_stress_cmd", "landing/strut_displacement"):
        assert data[topic][1] == pytest.approx(series[topic], rel=1e-9, abs=1e-9), topic
    assert series["landing/pressure_fluid"].max() > series["landing/pressure_gas"][0]   # the strut moved
