"""Launch descriptions for ``ros2 launch mr_bringup <scenario>.launch.py`` (full ROS 2 installs).

The launch file reads the same scenario file as ``mrs run`` and starts the same executables
with the same parameters (including the lockstep peer counts), plus the bag recorder.
Arguments: ``bag:=DIR`` (default ``runs/<scenario>-launch``), ``mode:=lockstep|realtime``,
``duration:=S``.
"""

from __future__ import annotations

from mr_bringup.runner import node_parameters, peer_counts
from mr_bringup.scenario import load_scenario
from mr_core import topics


def nodes_for(scenario_name: str, bag: str, mode: str | None = None, duration: float | None = None) -> list:
    """``launch_ros`` Node actions of the scenario's graph (recorder first)."""
    from launch_ros.actions import Node

    scenario = load_scenario(scenario_name, mode=mode, duration=duration)
    peers = peer_counts(scenario, recording=True)
    actions = [Node(package="mr_bringup", executable="bag_recorder", name="recorder", output="screen",
                    parameters=[{"bag": bag, "topics": [topics.absolute(t) for t in scenario.topics()],
                                 "mode": scenario.mode, "h": scenario.h, "steps": scenario.steps}])]
    for node, (package, exe) in scenario.companions.items():  # read their node's parameters, as in mrs run
        actions.append(Node(package=package, executable=exe, name=f"{node}_{exe}", output="screen",
                            parameters=[node_parameters(scenario.nodes[node], scenario, peers)]))
    for name, spec in scenario.nodes.items():
        actions.append(Node(package=spec.package, executable=spec.executable, name=name, output="screen",
                            parameters=[node_parameters(spec, scenario, peers)]))
    return actions


def generate(scenario_name: str):
    """A LaunchDescription with ``bag``, ``mode`` and ``duration`` launch arguments."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.substitutions import LaunchConfiguration

    def setup(context):
        mode = LaunchConfiguration("mode").perform(context) or None
        duration = LaunchConfiguration("duration").perform(context)
        return nodes_for(scenario_name, LaunchConfiguration("bag").perform(context), mode,
                         float(duration) if duration else None)

    return LaunchDescription([
        DeclareLaunchArgument("bag", default_value=f"runs/{scenario_name}-launch", description="output bag"),
        DeclareLaunchArgument("mode", default_value="", description="lockstep or realtime (default: scenario)"),
        DeclareLaunchArgument("duration", default_value="", description="duration [s] (default: scenario)"),
        OpaqueFunction(function=setup),
    ])
