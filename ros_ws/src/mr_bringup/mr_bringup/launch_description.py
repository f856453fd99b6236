"""Launch descriptions for ``ros2 launch mr_bringup scenario.launch.py scenario:=NAME|PATH`` (full ROS 2 installs).

The launch file reads the same scenario file as ``mrs run`` and starts the same executables
with the same parameters (including the lockstep peer counts), plus the bag recorder, each node
in its own process.
Arguments: ``scenario:=NAME|PATH`` (a shipped scenario or a scenario YAML file; required),
``bag:=DIR`` (default ``runs/<scenario>-launch``), ``mode:=lockstep|realtime``, ``duration:=S``
(defaults: the scenario file's), ``live:=PORT`` (the live view for Foxglove on 127.0.0.1:PORT; default: none).
"""

from __future__ import annotations

from mr_bringup.live_view import LiveOptions
from mr_bringup.runner import LIVE_VIEW, graph_tokens, node_parameters, peer_counts
from mr_bringup.scenario import load_scenario
from mr_core import topics


def node_specs(scenario_name: str, bag: str | None = None, mode: str | None = None,
               duration: float | None = None, live: LiveOptions | None = None) -> list[dict]:
    """Keyword arguments of the ``launch_ros`` Node actions of the scenario's graph (recorder first, the live view
    last when ``live`` is given).

    ``scenario_name`` is a shipped scenario's name or a path to a scenario file; ``bag`` defaults to
    ``runs/<scenario>-launch``.
    """
    scenario = load_scenario(scenario_name, mode=mode, duration=duration)
    peers = peer_counts(scenario, recording=True)
    tokens = graph_tokens(scenario)
    specs = [dict(package="mr_bringup", executable="bag_recorder", name="recorder", output="screen",
                  parameters=[{"bag": bag or f"runs/{scenario.name}-launch",
                               "topics": [topics.absolute(t) for t in scenario.topics()],
                               "mode": scenario.mode, "h": scenario.h, "steps": scenario.steps}])]
    for node, (package, exe) in scenario.companions.items():  # read their node's parameters, as in mrs run
        specs.append(dict(package=package, executable=exe, name=f"{node}_{exe}", output="screen",
                          parameters=[node_parameters(scenario.nodes[node], scenario, peers, tokens)]))
    for name, spec in scenario.nodes.items():
        specs.append(dict(package=spec.package, executable=spec.executable, name=name, output="screen",
                          parameters=[node_parameters(spec, scenario, peers, tokens)],
                          **({"remappings": list(spec.remap.items())} if spec.remap else {})))
    if live is not None:
        specs.append(dict(package="mr_bringup", executable="live_view", name=LIVE_VIEW, output="screen",
                          parameters=[live.parameters(specs[0]["parameters"][0]["topics"], scenario.mode,
                                                      scenario.h, scenario.steps)]))
    return specs


def nodes_for(scenario_name: str, bag: str | None = None, mode: str | None = None,
              duration: float | None = None, live: LiveOptions | None = None) -> list:
    """``launch_ros`` Node actions of the scenario's graph (recorder first), see :func:`node_specs`."""
    from launch_ros.actions import Node

    return [Node(**spec) for spec in node_specs(scenario_name, bag, mode, duration, live)]


def generate(scenario_name: str | None = None):
    """A LaunchDescription with ``scenario``, ``bag``, ``mode`` and ``duration`` launch arguments.

    ``scenario`` is required unless ``scenario_name`` gives its default.
    """
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.substitutions import LaunchConfiguration

    def setup(context):
        mode = LaunchConfiguration("mode").perform(context) or None
        duration = LaunchConfiguration("duration").perform(context)
        live = LaunchConfiguration("live").perform(context)
        return nodes_for(LaunchConfiguration("scenario").perform(context),
                         LaunchConfiguration("bag").perform(context) or None, mode,
                         float(duration) if duration else None, LiveOptions(port=int(live)) if live else None)

    scenario_default = {} if scenario_name is None else {"default_value": scenario_name}
    return LaunchDescription([
        DeclareLaunchArgument("scenario", **scenario_default,
                              description="a shipped scenario's name or a path to a scenario YAML file"),
        DeclareLaunchArgument("bag", default_value="", description="output bag (default: runs/<scenario>-launch)"),
        DeclareLaunchArgument("mode", default_value="", description="lockstep or realtime (default: scenario)"),
        DeclareLaunchArgument("duration", default_value="", description="duration [s] (default: scenario)"),
        DeclareLaunchArgument("live", default_value="", description="serve the graph to Foxglove on "
                              "ws://127.0.0.1:PORT (default: no live view)"),
        OpaqueFunction(function=setup),
    ])
