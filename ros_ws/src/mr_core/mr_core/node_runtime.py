"""The thin rclpy shell around a block (DESIGN 2 and 4).

``BlockNode`` translates messages, parameters, clocks and lifecycle; the physics is the block's.
It runs in one of two clock modes:

lockstep
    Synchronous dataflow over reliable keep-all topics.  Nothing is published until every
    output has its expected subscribers and every input a publisher (``lockstep.peers``).  The
    node then publishes its initial tokens (the block's outputs at t0) and fires step k once it
    holds the k-th message of every input.  The *pacer* (the plant) also publishes ``/clock``
    and stops after ``steps`` steps; a *source* (the road) fires on ``/clock``, one sample ahead.
    A step that cannot complete within ``lockstep.timeout_s`` aborts the node with an error
    naming the missing topics and their publishers.
realtime
    Wall clock.  The pacer and sources step on a timer at the exchange rate; elements fire when
    their trigger input (the first input) arrives; every other input is held (zero-order hold).
    Deadline misses, input ages and loop latency go to ``/diagnostics``.

Non-finite or out-of-range inputs are rejected: counted, warned about (throttled), and the
last good value is used in their place (DESIGN 7).
"""

from __future__ import annotations

import collections
import itertools
import math
import os
import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg

from mr_core import ros_io, topics
from mr_core.block import Block, ParameterError, ParamSpec

#: Largest magnitude accepted on any input topic (a sanity bound, SI units).
INPUT_LIMIT = 1e7

NODE_PARAMS = (
    ParamSpec("mode", "lockstep", "clock mode (DESIGN 4)", kind="str", choices=("lockstep", "realtime"),
              batchable=False),
    ParamSpec("h", 1e-3, "exchange step", unit="s", lo=1e-6, hi=1.0, batchable=False),
    ParamSpec("steps", 0, "steps the pacer runs, lockstep; realtime: runs steps * h of wall time (0: until "
              "stopped)", kind="int", lo=0, hi=10**10, batchable=False),
    ParamSpec("lockstep.timeout_s", 10.0, "abort when a step cannot complete within this time", unit="s",
              lo=0.1, hi=3600.0, batchable=False),
    ParamSpec("lockstep.settle_s", 0.2, "wait after all peers matched before the first message", unit="s",
              lo=0.0, hi=60.0, batchable=False),
    ParamSpec("realtime.stale_s", 0.1, "realtime: an input older than this is reported stale (its last value is "
              "held)", unit="s", lo=1e-3, hi=60.0, batchable=False),
)


class SetupError(RuntimeError):
    """A node that cannot start (e.g. its hardware I/O cannot be opened); the message says why."""


class BlockNode(Node):
    """Generic node for one block.  Subclasses set ``MODELS`` (model name -> block class)."""

    MODELS: dict[str, type[Block]] = {}
    EXTRA_PARAMS: tuple[ParamSpec, ...] = ()  # node-level parameters of a subclass (read-only)
    SUPERVISED: tuple[str, ...] = ()  # inputs a subclass supervises itself (a watchdog): no stale report
    ROLE = "element"  # "pacer" (publishes /clock, stops after `steps`), "source" (fires on /clock)

    def __init__(self, name: str, **kwargs) -> None:
        super().__init__(name, **kwargs)
        self._error: str | None = None
        self.finished = False
        self.done = Future()
        model_spec = ParamSpec("model", next(iter(self.MODELS)), "block model of this node", kind="str",
                               choices=tuple(self.MODELS), batchable=False)
        node_values = self._declare(NODE_PARAMS + (model_spec,))
        self.mode = node_values["mode"]
        self.h = node_values["h"]
        self.steps = node_values["steps"]
        self.timeout = node_values["lockstep.timeout_s"]
        self.settle = node_values["lockstep.settle_s"]
        self.stale_s = node_values["realtime.stale_s"]
        self.stale_inputs: set[str] = set()
        self._live: set[str] = set()  # inputs heard from since this node started (start-up is not staleness)
        self.stale_events = 0
        peers = self.declare_parameter(
            "lockstep.peers", [""],
            ros_io.ParameterDescriptor(description="expected subscribers per output, 'topic=count'",
                                       read_only=True)).value
        self.peers = dict(_parse_peer(p) for p in peers if p)
        self.block_cls: type[Block] = self.MODELS[node_values["model"]]
        self.block_params = self._declare(self.block_cls.PARAMS)
        self.extra = self._declare(self.EXTRA_PARAMS)
        self.block: Block | None = self.make_block()
        self.enabled = True  # a lifecycle subclass gates running on its active state
        self.add_on_set_parameters_callback(self._on_set_parameters)

        q = ros_io.qos(self.mode)
        self.pubs = {t: self.create_publisher(ros_io.msg_class(t), t, q) for t in self.block_cls.OUTPUTS}
        self.last = {t: 0.0 for t in self.block_cls.INPUTS}
        self.arrival = {t: None for t in self.block_cls.INPUTS}
        self.queues = {t: collections.deque() for t in self.block_cls.INPUTS}
        for t in self.block_cls.INPUTS:
            self.create_subscription(ros_io.msg_class(t), t, lambda m, t=t: self._on_input(t, m), q)
        lockstep_pacer = self.ROLE == "pacer" and self.mode == "lockstep"
        self.clock_pub = self.create_publisher(ClockMsg, topics.CLOCK_TOPIC, q) if lockstep_pacer else None
        if self.ROLE == "source" and self.mode == "lockstep":
            self.create_subscription(ClockMsg, topics.CLOCK_TOPIC, self._on_clock, q)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS_TOPIC, 10)

        self.k = 0
        self.rejected = 0
        self.nonfinite_outputs = 0
        self.published: dict[str, float] = {}
        self.deadline_misses = 0
        self.latency = collections.deque(maxlen=200_000)  # step latencies [s] of the run (the last 200 000)
        self.started = False
        self._matched_at = None
        self._last_progress = time.monotonic()
        self._t_start = None
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.01, self._supervise, clock=wall)
        self.create_timer(1.0, self._publish_diagnostics, clock=wall)
        self.get_logger().info(
            f"{self.block_cls.NAME} block, {self.mode} mode, h = {self.h} s"
            + (f", {self.steps} steps" if self.steps else ""))

    def make_block(self) -> Block | None:
        """The block, reset with the declared parameters (a lifecycle node defers this to configure)."""
        block = self.block_cls()
        block.reset(self.block_params)
        return block

    # ----------------------------------------------------------------- parameters
    def _declare(self, specs) -> dict:
        """Declare ``specs`` as ROS parameters with ranges; return the validated values."""
        values = {}
        for spec in specs:
            try:
                value = self.declare_parameter(spec.name, ros_io.ros_default(spec), ros_io.descriptor(spec)).value
            except Exception as exc:  # rclpy raises several exception types for bad overrides
                raise ParameterError(
                    f"{self.get_name()}: parameter '{spec.name}': {exc}; allowed: {spec.allowed()}") from None
            values[spec.name] = spec.check(value, self.get_name())
        return values

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in {s.name for s in self.block_cls.PARAMS}}
        others = [p.name for p in params if p.name not in changes and p.name != "use_sim_time"]
        if others:
            return SetParametersResult(successful=False, reason=f"read-only while running: {', '.join(others)}")
        if changes and self.block is None:
            return SetParametersResult(successful=False, reason="not configured: set parameters before configure")
        try:
            self.block.set_runtime_params(changes)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if changes:
            self.get_logger().info(f"runtime parameters changed: {changes}")
        return SetParametersResult(successful=True)

    # ----------------------------------------------------------------- inputs
    def _on_input(self, topic: str, msg) -> None:
        value = ros_io.to_value(msg)
        if not (math.isfinite(value) and abs(value) <= INPUT_LIMIT):
            self.rejected += 1
            self.get_logger().warning(
                f"rejected {value!r} on '{topic}' (allowed: finite, |x| <= {INPUT_LIMIT:g}); "
                f"using last good value {self.last[topic]!r} ({self.rejected} rejected so far)",
                throttle_duration_sec=1.0)
            value = self.last[topic]
        self.last[topic] = value
        self.arrival[topic] = time.monotonic()
        if self.started:
            self._live.add(topic)
        if self.mode == "lockstep":
            self.queues[topic].append(value)
            self._fire_ready()
        elif self.started and self.ROLE == "element" and topic == self.block_cls.INPUTS[0]:
            self._step(self.last)

    def _on_clock(self, _msg) -> None:
        if self.started:
            self._step({})

    def _fire_ready(self) -> None:
        if not self.started or self.finished:
            return
        while self.block_cls.INPUTS and all(self.queues.values()):
            self._step({t: q.popleft() for t, q in self.queues.items()})
            if self.finished:
                return

    # ----------------------------------------------------------------- stepping
    def _step(self, values: dict) -> None:
        t0 = time.perf_counter()
        inputs = {t: np.array([v]) for t, v in self.filter_inputs(dict(values)).items()}
        out = self.block.step(inputs, self.h)
        self.k += 1
        self._publish(out)
        self.latency.append(time.perf_counter() - t0)
        self._last_progress = time.monotonic()
        if self.ROLE == "pacer" and (self._done_steps() or getattr(self.block, "finished", False)):
            self._finish()
        elif self.ROLE == "source" and self.mode == "realtime" and self._done_steps():
            self._finish()  # a realtime source ends with the run too, so every count is exact

    def _done_steps(self) -> bool:
        """Lockstep: ``steps`` steps taken; realtime: ``steps * h`` of wall time elapsed (a late loop takes
        fewer steps, each missed tick counted as a deadline miss, but the run lasts what was asked)."""
        if not self.steps:
            return False
        if self.mode == "lockstep":
            return self.k >= self.steps
        return time.monotonic() - self._t_start >= self.steps * self.h

    def _check_stale(self, now: float) -> None:
        """Realtime: report an input whose publisher went quiet (dead node, cut link) and its recovery."""
        for topic in self._live:
            if topic in self.SUPERVISED:
                continue
            age = now - self.arrival[topic]
            if age > self.stale_s and topic not in self.stale_inputs:
                self.stale_inputs.add(topic)
                self.stale_events += 1
                self.get_logger().error(f"input '{topic}' stale for {age * 1e3:.0f} ms "
                                        f"(> {self.stale_s * 1e3:.0f} ms): holding its last value {self.last[topic]!r}")
            elif age <= self.stale_s and topic in self.stale_inputs:
                self.stale_inputs.discard(topic)
                self.get_logger().warning(f"input '{topic}' fresh again: recovered")

    def filter_inputs(self, values: dict) -> dict:
        """Hook for nodes that supervise inputs (e.g. the damper's watchdog)."""
        return values

    def _publish(self, out: dict) -> None:
        t = self.k * self.h if self.mode == "lockstep" else self.get_clock().now().nanoseconds * 1e-9
        for topic, pub in self.pubs.items():
            value = float(out[topic][0])
            if not math.isfinite(value):  # never put a non-finite value on the wire (DESIGN 7)
                self.nonfinite_outputs += 1
                self.get_logger().error(f"block computed {value!r} for '{topic}' at step {self.k}: publishing the "
                                        f"last good value {self.published.get(topic, 0.0)!r} instead",
                                        throttle_duration_sec=1.0)
                value = self.published.get(topic, 0.0)
            self.published[topic] = value
            pub.publish(ros_io.to_msg(topic, value, t, self.get_name()))
        if self.clock_pub is not None:
            self.clock_pub.publish(ClockMsg(clock=ros_io.stamp(t)))

    def _finish(self) -> None:
        self.finished = True
        for pub in [p for p in [*self.pubs.values(), self.clock_pub] if p is not None]:
            pub.wait_for_all_acked(rclpy.duration.Duration(seconds=self.timeout))
        self.get_logger().info(f"finished after {self.k} steps")
        self.done.set_result(0)

    # ----------------------------------------------------------------- supervision
    def _unmatched(self) -> list[str]:
        missing = []
        for topic, pub in self.pubs.items():
            want = self.peers.get(topics.absolute(topic), 1)
            if pub.get_subscription_count() < want:
                missing.append(f"{topic} (subscribers {pub.get_subscription_count()}/{want})")
        if self.clock_pub is not None:
            want = self.peers.get(topics.CLOCK_TOPIC, 1)
            if self.clock_pub.get_subscription_count() < want:
                missing.append(f"{topics.CLOCK_TOPIC} (subscribers {self.clock_pub.get_subscription_count()}/{want})")
        clocked = self.ROLE == "source" and self.mode == "lockstep"
        for topic in self.block_cls.INPUTS + ((topics.CLOCK_TOPIC,) if clocked else ()):
            if self.count_publishers(topic) < 1:
                missing.append(f"{topic} (no publisher)")
        return missing

    def _supervise(self) -> None:
        if self.finished or self._error or not self.enabled:
            return
        now = time.monotonic()
        if not self.started:
            missing = self._unmatched()
            if missing:
                if now - self._last_progress > max(self.timeout, 30.0):
                    self._fail(f"peers never matched: {', '.join(missing)}")
                return
            if self._matched_at is None:
                self._matched_at = now
            if now - self._matched_at >= self.settle:
                self._start()
            return
        if self.mode == "realtime":
            self._check_stale(now)  # also for an element whose every input has gone quiet (it does not step)
        if self.mode == "lockstep" and now - self._last_progress > self.timeout:
            waiting = [t for t, q in self.queues.items() if not q]
            pending = any(self.queues.values()) or self.ROLE == "pacer"
            if waiting and pending:
                who = {t: sorted({i.node_name for i in self.get_publishers_info_by_topic(t)}) for t in waiting}
                detail = ", ".join(f"'{t}' from {', '.join(who[t]) or 'no publisher'}" for t in waiting)
                self._fail(f"step {self.k} did not complete within {self.timeout} s: no message on {detail}")

    def _start(self) -> None:
        self.started = True
        self._t_start = time.monotonic()
        self._last_progress = self._t_start
        out = {t: np.asarray(v) for t, v in self.block.reset(self.block.params).items()}
        self._publish(out)
        if self.mode == "realtime" and self.ROLE in ("pacer", "source"):
            self.create_timer(self.h, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info("all peers matched; running")
        self._fire_ready()

    def _tick(self) -> None:
        if self.finished:
            return
        self._step(dict(self.last))
        # a missed deadline is a tick of the wall-clock schedule that did not run in time: the timer does
        # not catch up, so the ticks the loop is behind the schedule are the ones it missed
        behind = int((time.monotonic() - self._t_start) / self.h) - self.k
        self.deadline_misses = max(self.deadline_misses, behind)

    def _fail(self, reason: str) -> None:
        self._error = reason
        self.get_logger().error(reason)
        self.done.set_result(2)

    # ----------------------------------------------------------------- diagnostics
    def diagnostic_values(self) -> dict:
        """Key/values for ``/diagnostics``; subclasses may add their own."""
        now = time.monotonic()
        recent = list(itertools.islice(reversed(self.latency), 1000))  # the last second at 1 kHz
        lat = np.array(recent) * 1e3 if recent else np.zeros(1)
        ages = {f"input_age_ms.{t}": f"{(now - self.arrival[t]) * 1e3:.3f}" for t in sorted(self._live)}
        return {"mode": self.mode, "steps": str(self.k), "rejected_inputs": str(self.rejected),
                "stale_inputs": ",".join(sorted(self.stale_inputs)), "stale_events": str(self.stale_events),
                "nonfinite_outputs": str(self.nonfinite_outputs),
                "deadline_misses": str(self.deadline_misses), "step_latency_p50_ms": f"{np.median(lat):.4f}",
                "step_latency_max_ms": f"{lat.max():.4f}", **ages}

    def on_exit(self) -> None:
        """Called once before the node is destroyed (interrupt, finish or failure): logs the step count."""
        lat = np.array(self.latency) * 1e3 if self.latency else np.zeros(1)
        self.get_logger().info(f"exit after {self.k} steps ({self.deadline_misses} deadline misses); step latency "
                               f"p50 {np.percentile(lat, 50):.4f} p99 {np.percentile(lat, 99):.4f} "
                               f"max {lat.max():.4f} ms")

    def health(self) -> tuple[int, str]:
        """Diagnostic level and message; subclasses may report their own faults."""
        if self._error:
            return DiagnosticStatus.ERROR, self._error
        if self.stale_inputs:
            return DiagnosticStatus.WARN, f"stale input(s): {', '.join(sorted(self.stale_inputs))}"
        level = DiagnosticStatus.WARN if self.rejected or self.deadline_misses else DiagnosticStatus.OK
        return level, "running" if self.started else "waiting for peers"

    def _publish_diagnostics(self) -> None:
        level, message = self.health()
        status = DiagnosticStatus(level=level, name=self.get_fully_qualified_name(), hardware_id=self.block_cls.NAME,
                                  message=message,
                                  values=[KeyValue(key=k, value=v) for k, v in self.diagnostic_values().items()])
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(arr)


def _parse_peer(text: str) -> tuple[str, int]:
    topic, _, count = text.partition("=")
    return topics.absolute(topic.strip()), int(count)


def spin(node: Node, done: Future) -> None:
    """Spin ``node`` until ``done`` completes.

    rclpy's EventsExecutor (C++ event queue) by default: it is several times faster per
    callback than the SingleThreadedExecutor, which MRS_EXECUTOR=single selects instead.
    """
    if os.environ.get("MRS_EXECUTOR", "events") == "single":
        executor = SingleThreadedExecutor()
    else:
        from rclpy.experimental import EventsExecutor

        executor = EventsExecutor()
    executor.add_node(node)
    # Bounded waits: the EventsExecutor never returns from an unbounded wait on a future.
    while rclpy.ok() and not done.done():
        executor.spin_until_future_complete(done, timeout_sec=0.2)


def run(node_cls: type[BlockNode], name: str, args=None) -> int:
    """Entry point shared by every block node: spin until finished, failed or interrupted."""
    rclpy.init(args=args)
    code = 0
    node = None
    try:
        node = node_cls(name)
        spin(node, node.done)
        code = node.done.result() if node.done.done() else 0
    except (ParameterError, SetupError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.on_exit()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code
