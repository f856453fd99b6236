"""Bag recorder node: every graph topic to a rosbag2 bag (DESIGN 6), raw CDR, no re-serialising.

lockstep
    The k-th message of each data topic (and of /clock) is logged at sim time k h; messages past
    ``steps`` are not written.  The recorder closes the bag and exits by itself once every topic
    has all ``steps + 1`` samples.
realtime
    Messages are logged at their wall-clock arrival time until the node is stopped, or, after
    SIGUSR1 ("the run is over"), until no data message has come for ``idle_s``: the graph runner
    uses this so the recorder works off its whole backlog before it closes the bag.

SIGINT or SIGTERM closes the bag cleanly: nothing already received is lost.  The bag is also put
on disk every ``flush_s`` (0.5 s), so a SIGKILL loses at most the last ``flush_s`` of messages:
``mrs bag-repair BAG`` rebuilds a complete bag from what is on disk.

    ros2 run mr_bringup bag_recorder --ros-args -p bag:=/tmp/run1 -p topics:="['damper/force']"
"""

from __future__ import annotations

import signal
import sys
import time

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.task import Future

from mr_analysis.bags import BagWriter
from mr_core import ros_io, topics
from mr_core.node_runtime import spin


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__("recorder")

        def param(name, default, text):
            return self.declare_parameter(name, default, ParameterDescriptor(description=text, read_only=True)).value

        self.bag_path = param("bag", "", "output bag directory (must not exist)")
        wanted = [t for t in param("topics", [""], "topics to record (contract topic names)") if t]
        self.mode = param("mode", "lockstep", "clock mode: lockstep or realtime")
        self.h = param("h", 1e-3, "exchange step [s] (lockstep log times are k h)")
        self.steps = param("steps", 0, "lockstep: steps of the run (records steps + 1 samples per topic)")
        storage = param("storage", "mcap", "bag storage: mcap or sqlite3")
        flush_s = param("flush_s", 0.5, "put the bag on disk this often [s]: the most a SIGKILL can lose")
        self.idle_s = param("idle_s", 0.5, "realtime: after SIGUSR1, finish once no data message came for this long "
                            "[s] (the backlog is recorded)")
        self.last_msg = time.monotonic()
        self.ending = False  # set by SIGUSR1: the run is over
        if not self.bag_path or not wanted:
            raise ValueError("recorder: parameters 'bag' (a new directory) and 'topics' (non-empty) are required")
        self.done = Future()
        self.writer = BagWriter(self.bag_path, storage)
        self.writer.open()
        self.counts = {}
        self.received = 0
        names = [topics.absolute(t) for t in wanted]
        if topics.CLOCK_TOPIC not in names and self.mode == "lockstep":
            names.append(topics.CLOCK_TOPIC)
        q = ros_io.qos(self.mode)
        for name in names:
            self.writer.connection(name)
            self.counts[name] = 0
            self.create_subscription(ros_io.msg_class(name), name, lambda raw, n=name: self._on_msg(n, raw), q,
                                     raw=True)
        self.writer.connection(topics.DIAGNOSTICS_TOPIC)
        self.create_subscription(ros_io.msg_class(topics.DIAGNOSTICS_TOPIC), topics.DIAGNOSTICS_TOPIC,
                                 self._on_diagnostics, 100, raw=True)
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(flush_s, self.writer.flush, clock=wall)
        if self.mode == "realtime":
            self.create_timer(0.1, self._check_idle, clock=wall)
        self.get_logger().info(f"recording {len(names)} topics to {self.bag_path} ({storage}, {self.mode})")

    def _on_msg(self, name: str, raw: bytes) -> None:
        k = self.counts[name]
        self.counts[name] = k + 1
        self.received += 1
        if self.mode == "lockstep":
            if k > self.steps:
                return
            t_ns = int(round(k * self.h * 1e9))
        else:
            t_ns = time.time_ns()
            self.last_msg = time.monotonic()
        self.writer.write_raw(name, t_ns, raw)
        if self.mode == "lockstep" and k == self.steps and all(c > self.steps for c in self.counts.values()):
            self.get_logger().info(f"all {self.steps + 1} samples of {len(self.counts)} topics recorded")
            self.done.set_result(0)

    def _check_idle(self) -> None:
        if self.ending and time.monotonic() - self.last_msg > self.idle_s and not self.done.done():
            self.get_logger().info(f"no data for {self.idle_s} s after the end of the run: backlog recorded")
            self.done.set_result(0)

    def _on_diagnostics(self, raw: bytes) -> None:
        if self.mode == "lockstep":
            t_ns = int(round(max(self.counts[topics.CLOCK_TOPIC] - 1, 0) * self.h * 1e9))
        else:
            t_ns = time.time_ns()
        self.writer.write_raw(topics.DIAGNOSTICS_TOPIC, t_ns, raw)

    def close(self) -> None:
        self.writer.close()
        self.get_logger().info(f"bag closed: {self.received} messages")


def main(args=None):
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = RecorderNode()
        signal.signal(signal.SIGUSR1, lambda *_: setattr(node, "ending", True))
        spin(node, node.done)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, FileExistsError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    raise SystemExit(code)
