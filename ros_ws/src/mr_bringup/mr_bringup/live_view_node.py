"""Live view node: the running graph in Foxglove, over the Foxglove WebSocket protocol (foxglove-sdk).

Every graph topic is advertised with its ROS 2 schema and reaches the viewer decimated: ``rate_hz`` times a
second (50 by default) the node takes the latest sample of each topic and sends it, if it is new, as the graph's
own CDR message, logged at its stamp (sim time k h in lockstep, the step's wall time in realtime; over DDS, where a
Float64 has no stamp, k is the message's publication sequence number).  So the loop pays nothing per step for the
view:

in the graph container (``mrs run ... --live``, the default)
    the node *taps* the topics the container's nodes publish (:meth:`mr_runtime.intra_process.IntraProcessBus.tap`):
    each publication updates a cell, with no delivery and no callback; the samples are encoded and sent on the
    node's timer, in the host's idle time between steps.
on its own (``ros2 run mr_bringup live_view``, ``--process per-node``, topics of other processes)
    the node subscribes over DDS, best effort with a depth of one, on a hidden node that no executor spins: the
    middleware keeps only the newest sample, which the timer takes, so no Python runs per message.  A composed
    graph then publishes those topics on DDS too (a cost the container avoids).

``/diagnostics`` and ``/mrs/events`` are passed through as they come (once a second, and on every event).  In
lockstep the server also advertises the graph's sim time (Foxglove's ``time`` capability), from ``/clock``.
The server listens on ``host`` = 127.0.0.1 unless told otherwise (SECURITY.md).  With ``wait_for_client`` the
graph container builds the graph's nodes only once a client has subscribed, so nothing steps before someone
watches.

    ros2 run mr_bringup live_view --ros-args -p topics:="['plant/body_acceleration']" -p port:=8765
"""

from __future__ import annotations

import struct
import sys
import time

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from mr_bringup import live_view
from mr_core import topics
from mr_runtime import cdr, ros_io
from mr_runtime.host import Host
from mr_runtime.intra_process import IntraProcessBus

#: The DDS taps keep the newest sample only; best effort, so they never hold up a reliable publisher.
TAP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
_CLOCK = struct.Struct("<iI")


class LiveViewNode(Node):
    def __init__(self, bus: IntraProcessBus | None = None) -> None:
        super().__init__("live_view")

        def param(name, default, text, **ranges):
            return self.declare_parameter(name, default, ParameterDescriptor(description=text, read_only=True,
                                                                             **ranges)).value

        self.bus = bus if bus is not None else IntraProcessBus()
        wanted = [t for t in param("topics", [""], "graph topics to show (contract topic names)") if t]
        self.mode = param("mode", "lockstep", "clock mode of the graph: lockstep (sim time) or realtime")
        self.h = param("h", 1e-3, "exchange step [s]: in lockstep the k-th message of a topic is logged at k h",
                       floating_point_range=[FloatingPointRange(from_value=1e-6, to_value=1.0)])
        steps = param("steps", 0, "lockstep: the run's steps; the samples past them (a sampled element's token "
                      "beyond the end) are not shown, as the bag does not hold them (0: no limit)",
                      integer_range=[IntegerRange(from_value=0, to_value=2**62, step=1)])
        self.end_ns = int(round(steps * self.h * 1e9)) if self.mode == "lockstep" and steps else None
        lo, hi = live_view.RATE_RANGE_HZ
        self.rate_hz = live_view.check_rate(param(
            "rate_hz", live_view.DEFAULT_RATE_HZ, "messages per second and topic sent to the viewer [Hz]",
            floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi)]))
        host = param("host", live_view.DEFAULT_HOST, "address to listen on (127.0.0.1: this machine only; the "
                     "protocol has no authentication, SECURITY.md)")
        port = param("port", live_view.DEFAULT_PORT, "TCP port to listen on (0: any free port)",
                     integer_range=[IntegerRange(from_value=0, to_value=65535, step=1)])
        self.wait = param("wait_for_client", False, "in the graph container: build the graph's nodes only once a "
                          "client has subscribed, so the viewer sees the run from its first step")
        unknown = [t for t in wanted if topics.absolute(t) != topics.CLOCK_TOPIC and t.lstrip("/") not in topics.TOPICS]
        if not wanted or unknown:
            raise ValueError(f"live_view: parameter 'topics' must list contract topics; {unknown or 'none given'} "
                             f"{'is' if len(unknown) == 1 else 'are'} not; allowed: {', '.join(sorted(topics.TOPICS))}")
        self.names = [topics.absolute(t) for t in wanted]
        if self.mode == "lockstep" and topics.CLOCK_TOPIC not in self.names:
            self.names.append(topics.CLOCK_TOPIC)
        self.server = live_view.LiveServer("mrs live view", host, port, time=self.mode == "lockstep")
        self.channels = {n: self.server.channel(n, topics.msg_type(n)) for n in self.names}
        for name in (topics.DIAGNOSTICS_TOPIC, topics.EVENTS_TOPIC):
            self.channels[name] = self.server.channel(name, topics.msg_type(name))
        self._cells: dict[str, list] = {}  # in-process taps
        self._seen: dict[str, int] = {}  # samples of each tap already sent
        self._dds: dict[str, object] = {}  # DDS taps
        self._taps_node: Node | None = None
        self.sim_ns = 0  # lockstep: the graph's latest sim time
        self.sent = 0
        self.create_timer(1.0 / self.rate_hz, self._sample, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"live view on {self.server.url}: {len(self.names)} topics at {self.rate_hz:g} Hz "
                               "(Foxglove: Open connection > Foxglove WebSocket)")

    def wait_for_client(self) -> bool:
        """Block until a client subscribes (True) or the process is shut down (False)."""
        self.get_logger().info(f"live view: waiting for a client on {self.server.url} before the graph starts")
        if not self.server.wait_for_client(stop=lambda: not rclpy.ok(context=self.context)):
            return False
        self.get_logger().info(f"live view: {live_view.VIEWER_SUBSCRIBED}")
        return True

    def connect(self) -> None:
        """Tap the topics of this process's nodes; subscribe over DDS to the others and to the diagnostics."""
        over_dds = []
        for name in self.names:
            if self.bus.is_internal(name):
                self._cells[name] = self.bus.tap(name)
                self._seen[name] = 0
            else:
                over_dds.append(name)
        if over_dds:
            self._taps_node = rclpy.create_node(f"_{self.get_name()}_taps", context=self.context,
                                                start_parameter_services=False, enable_rosout=False)
            for name in over_dds:
                self._dds[name] = self._taps_node.create_subscription(ros_io.msg_class(name), name, _ignore,
                                                                      TAP_QOS, raw=True)
        for name, qos in ((topics.DIAGNOSTICS_TOPIC, 100), (topics.EVENTS_TOPIC, ros_io.latched_qos(100))):
            self.create_subscription(ros_io.msg_class(name), name, lambda raw, n=name: self._forward(n, raw), qos,
                                     raw=True)
        self.get_logger().info(f"live view: {len(self._cells)} topics in-process, {len(self._dds)} over DDS")

    def _now_ns(self) -> int:
        return self.sim_ns if self.mode == "lockstep" else time.time_ns()

    def _sample(self) -> None:
        """The timer: send each topic's newest sample, if it has not been sent."""
        channels, bus = self.channels, self.bus
        for name, cell in self._cells.items():
            if cell[2] == self._seen[name]:
                continue
            self._seen[name] = cell[2]
            value, stamp_ns = cell[0], cell[1]
            if self.end_ns is not None and stamp_ns > self.end_ns:
                continue
            if name == topics.CLOCK_TOPIC:
                self.sim_ns = stamp_ns
            channels[name].log(cdr.encode(name, value, stamp_ns, bus.publishers.get(name, "")), log_time=stamp_ns)
            self.sent += 1
        for name, sub in self._dds.items():
            newest = None
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                    newest = taken
            if newest is None:
                continue
            raw, info = newest
            if name == topics.CLOCK_TOPIC:  # the sim time it carries
                sec, nsec = _CLOCK.unpack_from(raw, 4)
                t_ns = self.sim_ns = sec * 1_000_000_000 + nsec
            elif self.mode == "lockstep":  # the k-th message on a topic belongs to step k (DESIGN 4)
                seq = info.get("publication_sequence_number")
                t_ns = int(round((seq - 1) * self.h * 1e9)) if seq else self.sim_ns
            else:
                t_ns = info["source_timestamp"]
            if self.end_ns is not None and t_ns > self.end_ns:
                continue
            channels[name].log(raw, log_time=t_ns)
            self.sent += 1
        if self.mode == "lockstep" and self.sim_ns:
            self.server.broadcast_time(self.sim_ns)

    def _forward(self, name: str, raw: bytes) -> None:
        self.channels[name].log(raw, log_time=self._now_ns())

    def close(self) -> None:
        self.server.close()
        if self._taps_node is not None:
            self._taps_node.destroy_node()
        self.get_logger().info(f"live view closed: {self.sent} messages sent")


def _ignore(_msg) -> None:
    """The DDS taps are read by the timer, never by an executor."""


def main(args=None):
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = LiveViewNode()
        Host([node], node.bus).spin(lambda: False)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    raise SystemExit(code)
