"""Launch file: one generic scenario.launch.py that reads the same scenario file as ``mrs run``.

The node list is checked here; building the LaunchDescription itself needs launch_ros (full ROS 2 only).
"""

import importlib.util
import pathlib
import shutil

import pytest

from mr_bringup.launch_description import node_specs
from mr_bringup.scenario import find_scenario_dir, load_scenario, scenario_names

LAUNCH_DIR = pathlib.Path(__file__).resolve().parents[1] / "ros_ws" / "src" / "mr_bringup" / "launch"


def expected_nodes(scenario) -> dict[str, tuple[str, str]]:
    """Node name -> (package, executable): the recorder, the scenario's nodes and their companions."""
    return {"recorder": ("mr_bringup", "bag_recorder"),
            **{f"{node}_{exe}": (package, exe) for node, (package, exe) in scenario.companions.items()},
            **{name: (spec.package, spec.executable) for name, spec in scenario.nodes.items()}}


def test_one_generic_launch_file():
    assert [p.name for p in LAUNCH_DIR.glob("*.launch.py")] == ["scenario.launch.py"]


@pytest.mark.parametrize("name", scenario_names())
def test_launch_starts_the_scenario_graph(name):
    """Every node of the scenario with its executable and the parameters ``mrs run`` gives it."""
    scenario = load_scenario(name)
    specs = node_specs(name)
    assert specs[0]["name"] == "recorder"
    assert {s["name"]: (s["package"], s["executable"]) for s in specs} == expected_nodes(scenario)
    recorder = specs[0]["parameters"][0]
    assert recorder["bag"] == f"runs/{name}-launch"
    assert (recorder["mode"], recorder["h"], recorder["steps"]) == (scenario.mode, scenario.h, scenario.steps)
    for spec in specs[1:]:
        params = spec["parameters"][0]
        assert (params["mode"], params["h"]) == (scenario.mode, scenario.h)
        assert params["use_sim_time"] == (scenario.mode == "lockstep")


def test_launch_takes_a_path_mode_duration_and_bag(tmp_path):
    path = tmp_path / "my_case.yaml"
    shutil.copy(find_scenario_dir() / "sdof_passive.yaml", path)
    scenario = load_scenario(str(path), mode="realtime", duration=2.0)
    assert [s["parameters"][0]["bag"] for s in node_specs(str(path))[:1]] == ["runs/my_case-launch"]
    specs = node_specs(str(path), bag="/tmp/bag", mode="realtime", duration=2.0)
    assert {s["name"]: (s["package"], s["executable"]) for s in specs} == expected_nodes(scenario)
    recorder = specs[0]["parameters"][0]
    assert (recorder["bag"], recorder["mode"], recorder["steps"]) == ("/tmp/bag", "realtime", scenario.steps)
    assert all(s["parameters"][0]["mode"] == "realtime" for s in specs)


@pytest.mark.skipif(importlib.util.find_spec("launch_ros") is None,
                    reason="launch_ros is not importable (no full ROS 2 install; PyPI has no launch_ros wheel)")
@pytest.mark.parametrize("name", scenario_names())
def test_launch_description_builds(name):
    """``ros2 launch mr_bringup scenario.launch.py scenario:=NAME``: its actions start the scenario's nodes."""
    from launch import LaunchContext
    from launch_ros.actions import Node

    spec = importlib.util.spec_from_file_location("scenario_launch", LAUNCH_DIR / "scenario.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    context = LaunchContext()
    context.launch_configurations["scenario"] = name  # as given on the command line
    actions = []
    for entity in description.entities:  # argument declarations, then the OpaqueFunction making the nodes
        actions += entity.execute(context) or []
    assert all(isinstance(a, Node) for a in actions)
    assert sorted((a.node_package, a.node_executable) for a in actions) == sorted(
        expected_nodes(load_scenario(name)).values())
    with pytest.raises(RuntimeError, match="scenario"):  # scenario:= is required
        module.generate_launch_description().entities[0].execute(LaunchContext())


def test_launch_with_the_live_view():
    """``live:=PORT``: the live view node, last, with the recorder's topics and the run's clock mode."""
    from mr_bringup.live_view import LiveOptions

    specs = node_specs("quarter_car_onoff", live=LiveOptions(port=8800))
    live = specs[-1]
    assert (live["package"], live["executable"], live["name"]) == ("mr_bringup", "live_view", "live_view")
    params = live["parameters"][0]
    assert params["topics"] == specs[0]["parameters"][0]["topics"]
    assert (params["port"], params["host"], params["rate_hz"], params["mode"]) == (8800, "127.0.0.1", 50.0,
                                                                                  "lockstep")
    assert "live_view" not in {s["name"] for s in node_specs("quarter_car_onoff")}
