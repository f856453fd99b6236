"""One operating point of each study runs as a ROS graph and matches the offline number.

The Table 5-1 linearised skyhook isolator, the Table 5-4 linearised modified skyhook quarter car,
and the fully active benchmark, whose ideal force actuator replaces the damper node.
"""

import pytest

from mrs_testing.graph_util import mrs_json, needs_install

pytestmark = [needs_install, pytest.mark.graph]


@pytest.mark.timeout(300)
@pytest.mark.parametrize("scenario", ["sdof_linearised_skyhook", "quarter_car_linearised_modified_skyhook",
                                      "sdof_fully_active_skyhook"])
def test_graph_matches_offline(scenario, domain, tmp_path):
    args = ["--duration", "3.0", "--no-plots"]
    graph = mrs_json(["run", scenario, "--bag", str(tmp_path / "graph"), *args], domain)
    offline = mrs_json(["sim", scenario, "--bag", str(tmp_path / "sim"), *args], domain)
    assert graph["steps"] == offline["steps"] == 3000
    for key, value in offline["metrics"].items():
        print(f"{scenario} {key}: graph {graph['metrics'][key]!r} offline {value!r}")
        assert graph["metrics"][key] == pytest.approx(value, rel=1e-9, abs=0.0)
