"""The quarter car on estimated states as a ROS graph (issue 19): the sensors and state_estimator nodes, the
controller's inputs remapped to the estimates (ROS remapping, ``-r controller:plant/body_velocity:=...``), in
lockstep equal to ``mrs sim``, composed and one process per node; the bag holds the true states beside the
estimates and the sensors' Imu messages."""

import numpy as np
import pytest

from mr_analysis.bags import read_bag
from mrs_testing.graph_util import mrs_json, needs_install

pytestmark = [needs_install, pytest.mark.graph]
DURATION = "2.5"
SCENARIO = "quarter_car_onoff_kalman"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from mr_bringup.runner import claim_domain_id

    out = tmp_path_factory.mktemp("estimation")
    domain, lock = claim_domain_id()
    try:
        common = ["--duration", DURATION, "--no-plots", "--set", "estimator.start_s=1.0"]
        graph = mrs_json(["run", SCENARIO, *common, "--bag", str(out / "graph")], domain)
        per_node = mrs_json(["run", SCENARIO, *common, "--bag", str(out / "per_node"), "--process", "per-node"],
                            domain)
        offline = mrs_json(["sim", SCENARIO, *common, "--bag", str(out / "sim")], domain)
    finally:
        lock.close()
    return graph, per_node, offline


@pytest.mark.timeout(400)
def test_graph_equals_sim_composed_and_per_node(runs):
    graph, per_node, offline = runs
    assert offline["backend"] == "compiled"
    assert graph["steps"] == per_node["steps"] == offline["steps"] == 2500
    for key, value in offline["metrics"].items():
        assert graph["metrics"][key] == pytest.approx(value, rel=1e-9), key
        assert per_node["metrics"][key] == pytest.approx(value, rel=1e-9), key


@pytest.mark.timeout(400)
def test_bag_holds_truth_estimates_and_imu(runs):
    graph, per_node, offline = runs
    g, types = read_bag(graph["bag"], with_types=True)
    s = read_bag(offline["bag"])
    p = read_bag(per_node["bag"])
    assert types["sensors/body_imu"] == "sensor_msgs/msg/Imu"
    for t in ("plant/body_velocity", "estimator/body_velocity", "estimator/sensor_fault", "sensors/body_imu",
              "damper/current_cmd"):
        assert len(g[t][1]) == 2501, t
        np.testing.assert_allclose(g[t][1], s[t][1], rtol=0, atol=1e-9 * max(1.0, np.abs(s[t][1]).max()), err_msg=t)
        np.testing.assert_array_equal(g[t][1], p[t][1], err_msg=t)
    # the controller read the estimates, not the truth: the estimate differs from the plant's velocity
    assert not np.array_equal(g["estimator/body_velocity"][1], g["plant/body_velocity"][1])
    assert np.all(g["estimator/sensor_fault"][1] == 0.0)
    imu = g["sensors/body_imu"][1]
    assert abs(np.mean(imu) - 9.80665) < 0.5  # specific force: +g at rest (REP 145), with the 25 mg offset
