"""``graph_container``: any set of the graph's nodes composed in one process, on one executor (DESIGN 4).

ROS 2 composition for rclpy.  rclpy has no component manager (no ``ros2 component load``), so
this is a static host: the nodes are named on the command line and built at start-up, each
with its own name, parameters (from the one params file, by node name), topics, services and
diagnostics, so outside tools see the same graph as with one process per node.  Lifecycle nodes
(the HILS bridge) live here too.  Contract topics between composed nodes go in-process
(:mod:`mr_runtime.intra_process`); everything else, and every topic another process subscribes to,
goes over Fast DDS as usual.  With ``--recorder`` the bag recorder is composed too: it gets the
samples in-process and writes the bag on a thread of its own.  With ``--live`` the live view
(:mod:`mr_bringup.live_view_node`) is composed too: it taps the in-process topics and serves them to Foxglove.

    graph_container road=road_profile.road_node:RoadNode plant=suspension_plant.plant_node:PlantNode \\
        --recorder --live --ros-args --params-file graph.params.yaml

The process ends when the pacer has finished and the bag is complete (exit 0), when a node
fails in lockstep (exit 2, the error on stderr), or on SIGINT/SIGTERM (every bag closed).
"""

from __future__ import annotations

import importlib
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.utilities import remove_ros_args

from mr_core.block import ParameterError
from mr_runtime.host import Host
from mr_runtime.intra_process import IntraProcessBus
from mr_runtime.node_runtime import SetupError
from mr_runtime.schedule import NodeState, Role

USAGE = "usage: graph_container NAME=module:Class ... [--recorder] [--live] --ros-args --params-file FILE"


def node_class(path: str):
    """``module:Class`` -> the class (a :class:`mr_runtime.node_runtime.BlockNode` subclass)."""
    module, _, cls = path.partition(":")
    try:
        return getattr(importlib.import_module(module), cls)
    except (ImportError, AttributeError) as exc:
        raise SetupError(f"graph_container: cannot load node class '{path}': {exc}") from None


def parse(argv: list[str]) -> tuple[list[tuple[str, str]], bool, bool]:
    nodes, recorder, live = [], False, False
    for arg in argv:
        if arg == "--recorder":
            recorder = True
        elif arg == "--live":
            live = True
        elif "=" in arg and ":" in arg:
            name, _, path = arg.partition("=")
            nodes.append((name, path))
        else:
            raise SetupError(f"graph_container: unexpected argument {arg!r}; {USAGE}")
    if not nodes and not recorder:
        raise SetupError(f"graph_container: no node to host; {USAGE}")
    return nodes, recorder, live


#: GIL hand-over interval [s] of the container: the recorder's writer thread gives the GIL back to the executor
#: thread within this (Python's default, 5 ms, would delay a 1 kHz step by up to five periods).
SWITCH_INTERVAL_S = 1e-4


def main(args=None) -> None:
    argv = sys.argv if args is None else args
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    rclpy.init(args=argv)
    nodes, recorder, viewer, code = [], None, None, 0
    try:
        specs, with_recorder, with_live = parse(remove_ros_args(argv)[1:])
        bus = IntraProcessBus()
        if with_live:  # first: with wait_for_client, no node exists (so none steps) until someone watches
            from mr_bringup.live_view_node import LiveViewNode

            viewer = LiveViewNode(bus=bus)
            if viewer.wait and not viewer.wait_for_client():
                raise ExternalShutdownException()
        nodes = [node_class(path)(name, bus=bus) for name, path in specs]
        if with_recorder:
            from mr_bringup.recorder_node import RecorderNode

            recorder = RecorderNode(bus=bus)
            signal.signal(signal.SIGUSR1, lambda *_: recorder.end_of_run())
        extra = [n for n in (recorder, viewer) if n is not None]
        pacer = next((n for n in nodes if n.ROLE is Role.PACER), None)
        host = Host([*nodes, *extra], bus)

        def finished() -> bool:
            failed = [n for n in nodes if n.state is NodeState.FAILED and n.lockstep]
            if failed:
                return True
            if pacer is not None and not pacer.done.done() or bus.pending():
                return False
            for n in nodes:
                if not n.lockstep:
                    n.end_run()  # realtime: no stale-input reports while the bag is completed
            if recorder is None:
                return pacer is not None
            recorder.end_of_run()
            return recorder.done.done()

        host.spin(finished)
        failed = [n for n in nodes if n.state is NodeState.FAILED and (n.lockstep or n is pacer)]
        for n in failed:
            print(f"error: node '{n.get_name()}': {n.error}", file=sys.stderr)
        code = 2 if failed else 0
    except (ParameterError, SetupError, ValueError, FileExistsError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # SIGINT/SIGTERM shut the context down while a callback was publishing (see mr_runtime.host.run)
    finally:
        for node in nodes:
            node.on_exit()
        if recorder is not None:
            recorder.close()
        if viewer is not None:
            viewer.close()
        for node in [*nodes, *(n for n in (recorder, viewer) if n is not None)]:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    raise SystemExit(code)
