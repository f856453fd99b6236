"""The thin rclpy shell around a block (DESIGN 2 and 4).

``BlockNode`` translates messages, parameters, clocks and lifecycle; the physics is the block's,
and *when* to step is the schedule's (:mod:`mr_runtime.schedule`, tested without DDS).  A node runs
in one of two clock modes:

lockstep
    Synchronous dataflow over reliable keep-all topics.  Nothing is published until every
    output has its expected subscribers and every input a publisher (``lockstep.peers``).  The
    node then publishes its initial tokens (the block's sampled outputs at t0; an input listed in
    ``lockstep.tokens`` holds one too, put there by the schedule, :mod:`mr_sim.dataflow`).  A
    direct-feedthrough output of step k is published as soon as the inputs it depends on hold
    their k-th message; step k fires (the block advances, its sampled outputs of step k+1 are
    published) once every input holds its k-th message.  The *pacer* (the plant) also publishes ``/clock``
    and stops after ``steps`` steps; a *source* (the road) fires on ``/clock``, one sample ahead.
    A step that cannot complete within ``lockstep.timeout_s`` fails the node naming the missing
    topics and their publishers.
realtime
    Locked to the wall clock (:class:`mr_runtime.schedule.RealtimeSchedule`): the pacer and the
    sources step k at ``t0 + k h``, driven by the process host (:mod:`mr_runtime.host`), which
    sleeps until the next step is due; a late tick is caught up with the inputs held, a backlog
    beyond ``realtime.max_catchup`` is skipped.  A source in another process than the pacer
    takes ``t0`` from the pacer (``/mrs/schedule``).  Elements fire when their trigger input (the
    first) arrives and hold every other input; arriving in-process, they fire once the samples
    published with it are delivered too.  The pacer publishes its feedthrough outputs group by
    group and lets the in-process elements answer in between (the damper's force of the plant's
    latest kinematics), then steps: Gauss-Seidel within the tick, as in lockstep.  Control-path
    subscriptions keep only the freshest sample (depth 1), so no old command is ever replayed from a queue.

Inputs arrive in-process (:mod:`mr_runtime.intra_process`, when the publisher is a node of the same
process) or over DDS.  An input's *age* is the time since its source stamped it: the publication
time of an in-process sample, the header stamp of a WrenchStamped or Imu, and for a Float64 over DDS
the time since it arrived (rclpy's EventsExecutor cannot deliver DDS sample info).

Non-finite or out-of-range inputs are rejected: counted, warned about (throttled), and the
last good value is used in their place (DESIGN 7).  Run events (stale inputs, fail-safe,
recovery) go to ``/mrs/events``; the node's final figures go to ``$MRS_SUMMARY_DIR/<node>.json``.

Hooks for subclasses (documented, the rest is private): :meth:`make_block`,
:meth:`filter_inputs`, :meth:`step_block`, :meth:`input_age`, :meth:`emit_event`, :meth:`fail`,
:meth:`pause`, :meth:`health`, :meth:`diagnostic_values`, :meth:`on_exit`, and the read-only
:attr:`state`, :attr:`running`, :attr:`started_at`, :attr:`error`.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMsg

from mr_core import kernels, topics
from mr_core.block import Block, ParameterError, ParamSpec
from mr_core.node_params import NODE_PARAMS
from mr_runtime import ros_io
from mr_runtime.intra_process import IntraProcessBus
from mr_runtime.schedule import LockstepSchedule, NodeState, RealtimeSchedule, Role, Samples

#: Largest magnitude accepted on any input topic (a sanity bound, SI units).
INPUT_LIMIT = 1e7
#: A node gives up waiting for its peers after this long (or lockstep.timeout_s if longer): a peer process may
#: compile its kernels first (numba, cold cache: tens of seconds on a busy two-core machine).
PEER_WAIT_S = 120.0

EVENTS_TOPIC = topics.EVENTS_TOPIC
SCHEDULE_TOPIC = topics.SCHEDULE_TOPIC


class SetupError(RuntimeError):
    """A node that cannot start (e.g. its hardware I/O cannot be opened); the message says why."""


class BlockNode(Node):
    """Generic node for one block.  Subclasses set ``MODELS`` (model name -> block class).

    ``bus`` is the process's intra-process bus (the container's); a node started on its own gets
    a bus of its own, so every input comes over DDS.  Call :meth:`connect` once every node of
    the process exists.
    """

    MODELS: dict[str, type[Block]] = {}
    EXTRA_PARAMS: tuple[ParamSpec, ...] = ()  # node-level parameters of a subclass (read-only)
    SUPERVISED: tuple[str, ...] = ()  # inputs a subclass supervises itself (a watchdog): no stale report
    ROLE = Role.ELEMENT

    def __init__(self, name: str, bus: IntraProcessBus | None = None, **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.bus = bus if bus is not None else IntraProcessBus()
        self._state = NodeState.WAITING
        self._error: str | None = None
        self.done = Future()
        model_spec = ParamSpec("model", next(iter(self.MODELS)), "block model of this node", kind="str",
                               choices=tuple(self.MODELS), batchable=False)
        node_values = self._declare(NODE_PARAMS + (model_spec,))
        self.mode = node_values["mode"]
        self.lockstep = self.mode == "lockstep"
        self.h = node_values["h"]
        self.steps = node_values["steps"]
        self.timeout = node_values["lockstep.timeout_s"]
        self.settle = node_values["lockstep.settle_s"]
        self.stale_s = node_values["realtime.stale_s"]
        self._slow = (node_values["test.slow_step_s"], node_values["test.slow_every"])
        peers = self.declare_parameter(
            "lockstep.peers", [""],
            ros_io.ParameterDescriptor(description="expected subscribers per output, 'topic=count'",
                                       read_only=True)).value
        self.peers = dict(_parse_peer(p) for p in peers if p)
        tokens = self.declare_parameter(
            "lockstep.tokens", [""],
            ros_io.ParameterDescriptor(description="inputs that hold an initial token, 'topic=value' (the schedule "
                                       "puts one where it opens a loop of direct-feedthrough blocks)",
                                       read_only=True)).value
        self.block_cls: type[Block] = self.MODELS[node_values["model"]]
        # the graph's name of each block topic (ROS remapping, ``-r [node:]topic:=graph_topic``): DDS endpoints
        # follow it in rcl; the in-process bus, the peer counts and the tokens use it here
        self.wire = {t: self.resolve_topic_name(t).lstrip("/") for t in (*self.block_cls.INPUTS,
                                                                          *self.block_cls.OUTPUTS)}
        block_topic = {w: t for t, w in self.wire.items()}
        self.tokens = {block_topic.get(t, t): v for t, v in (_parse_token(t) for t in tokens if t)}
        optional = self.declare_parameter(
            "inputs.optional", [""],
            ros_io.ParameterDescriptor(description="optional inputs of the block this node subscribes to (the "
                                       f"others it reads as {self.block_cls.OPTIONAL or 'none'}): "
                                       f"{', '.join(self.block_cls.OPTIONAL) or 'the block has none'}",
                                       read_only=True)).value
        optional = [t for t in optional if t]
        unknown = sorted(set(optional) - set(self.block_cls.OPTIONAL))
        if unknown:
            allowed = ", ".join(self.block_cls.OPTIONAL) or "nothing (the block has no optional inputs)"
            raise ParameterError(f"{name}: parameter 'inputs.optional' names {', '.join(unknown)}; allowed: {allowed}")
        self.fixed = {t: v for t, v in self.block_cls.OPTIONAL.items() if t not in optional}  # read, not subscribed
        self.inputs = tuple(t for t in self.block_cls.INPUTS if t not in self.fixed)
        self.block_params = self._declare(self.block_cls.PARAMS)
        self.feedthrough = self.block_cls.feedthrough_outputs(self.block_params)
        self.sampled = tuple(t for t in self.block_cls.OUTPUTS if t not in self.feedthrough)
        self._groups = _groups(self.block_cls, self.feedthrough, self.inputs)  # feedthrough outputs by their inputs
        self._done: set[int] = set()  # lockstep: the groups published for the current step
        self._final = False  # lockstep pacer: the last sample's feedthrough outputs are all that remains
        unknown = sorted(set(self.tokens) - set(self.inputs))
        if unknown:
            raise ParameterError(f"{name}: parameter 'lockstep.tokens' names {', '.join(unknown)}, which is not an "
                                 f"input; allowed: {', '.join(self.inputs)}")
        self.extra = self._declare(self.EXTRA_PARAMS)
        self._t0_outputs: dict | None = None  # the initial tokens from make_block, used once at the start
        self.block: Block | None = self.make_block()
        self._kernel = None
        self._out_kernel = None
        self.enabled = True  # a lifecycle subclass gates running on its active state
        self.add_on_set_parameters_callback(self._on_set_parameters)

        if self.lockstep:
            self.lockstep_schedule = LockstepSchedule(self.inputs, self.steps if self.ROLE is Role.PACER else 0)
        clocked = not self.lockstep and self.ROLE in (Role.PACER, Role.SOURCE)
        self.realtime_schedule = (RealtimeSchedule(self.h, node_values["realtime.max_catchup"], self.steps)
                                  if clocked else None)
        self.held = {t: 0.0 for t in self.inputs} | self.fixed
        self._source_ns: dict[str, int | None] = {t: None for t in self.inputs}
        self._live: set[str] = set()  # inputs heard from since the run started (start-up is not staleness)
        self.stale_inputs: set[str] = set()
        self.stale_events = 0

        pub_q = ros_io.qos(self.mode)
        self.pubs = {t: self.create_publisher(ros_io.msg_class(t), t, pub_q) for t in self.block_cls.OUTPUTS}
        self._msgs = {t: ros_io.msg_class(t)() for t in self.block_cls.OUTPUTS}  # built once, reused
        self._abs = {t: topics.absolute(self.wire[t]) for t in self.block_cls.OUTPUTS}
        for t in self.block_cls.OUTPUTS:
            self.bus.advertise(self.wire[t], name)
        self.clock_pub = None
        if self.ROLE is Role.PACER and self.lockstep:
            self.clock_pub = self.create_publisher(ClockMsg, topics.CLOCK_TOPIC, pub_q)
            self.bus.advertise(topics.CLOCK_TOPIC, name)
        self.schedule_pub = None
        if self.ROLE is Role.PACER and not self.lockstep:
            self.schedule_pub = self.create_publisher(ClockMsg, SCHEDULE_TOPIC, ros_io.latched_qos())
            self.bus.advertise(SCHEDULE_TOPIC, name)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS_TOPIC, 10)
        self.events_pub = self.create_publisher(DiagnosticArray, EVENTS_TOPIC, ros_io.latched_qos(depth=100))
        self.events: list[dict] = []

        self.k = 0
        self.rejected = 0
        self.nonfinite_outputs = 0
        self.published: dict[str, float] = {}
        self.latency = Samples()  # step latencies [s], the last 2^18 steps (preallocated: no growth)
        self.input_ages = Samples()  # the oldest held input at each step [s]
        self._dds_out: dict[str, bool] = {}  # output -> something outside the process subscribes (_watch_dds)
        self._matched_at = None
        self._last_progress = time.monotonic()
        self._t_start: float | None = None
        self._t_end: float | None = None
        self.waiting: dict[str, list[str]] = {}  # lockstep: inputs a timed-out step waited for, and publishers
        self._connected = False
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.01, self._supervise, clock=wall)
        self.create_timer(1.0, self._publish_diagnostics, clock=wall)
        self.get_logger().info(
            f"{self.block_cls.NAME} block, {self.mode} mode, h = {self.h} s"
            + (f", {self.steps} steps" if self.steps else ""))

    # ----------------------------------------------------------------- hooks and state
    def make_block(self) -> Block | None:
        """The block, reset with the declared parameters (a lifecycle node defers this to configure)."""
        block = self.block_cls()
        self._t0_outputs = block.reset(self.block_params)  # the initial tokens, kept for the start
        return block

    @property
    def state(self) -> NodeState:
        return self._state

    @property
    def running(self) -> bool:
        return self._state is NodeState.RUNNING

    @property
    def error(self) -> str | None:
        return self._error

    @property
    def started_at(self) -> float | None:
        """Monotonic time the run started (peers matched), or None."""
        return self._t_start

    def pause(self) -> None:
        """Stop stepping and wait for peers again (a lifecycle node's deactivate)."""
        if self._state is NodeState.RUNNING:
            self._state = NodeState.WAITING
            self._matched_at = None

    def end_run(self) -> None:
        """The graph's run is over (the pacer finished): stop stepping and supervising."""
        if self._state in (NodeState.WAITING, NodeState.RUNNING):
            self._state = NodeState.FINISHED

    def _inputs(self, values: dict) -> dict:
        """The block's inputs of this step: ``values`` and the optional inputs it reads without a subscription,
        through :meth:`filter_inputs` (a copy: the held values and the queues stay as they are)."""
        return self.filter_inputs({**values, **self.fixed}) if values or self.fixed else {}

    def filter_inputs(self, values: dict) -> dict:
        """Hook for nodes that supervise inputs (e.g. the damper's watchdog); ``values`` is a copy."""
        return values

    def step_block(self, inputs: dict) -> dict | None:
        """Advance the block one step (its compiled kernel where it has one) and return its sampled outputs of
        the next step; None: publish nothing."""
        if self._kernel is not None:
            return self._call(self._kernel, inputs, self.sampled)
        return self.block.step({t: np.array([v]) for t, v in inputs.items()}, self.h)

    def output_block(self, inputs: dict) -> dict | None:
        """The block's feedthrough outputs of this step (its compiled output kernel where it has one); None:
        publish nothing."""
        if self._out_kernel is not None:
            return self._call(self._out_kernel, inputs, self.feedthrough)
        return self.block.output({t: np.array([v]) for t, v in inputs.items()}, self.h)

    def _call(self, loaded: tuple, inputs: dict, outputs: tuple[str, ...]) -> dict:
        """One call of a loaded kernel (:meth:`_load_kernel`) on this step's inputs; its outputs by topic."""
        fn, state, ins, outs = loaded
        for arr, t in zip(ins, self.block_cls.INPUTS):
            arr[0] = inputs[t]
        fn(state, ins, outs, self.h)
        return dict(zip(outputs, outs))

    def input_age(self, topic: str, now_ns: int | None = None) -> float:
        """Age [s] of the held value of ``topic``: since its source stamped it (since the run started when
        none has come yet)."""
        now_ns = time.time_ns() if now_ns is None else now_ns
        src = self._source_ns[topic]
        if src is None:
            start = self._t_start if self._t_start is not None else time.monotonic()
            return time.monotonic() - start
        return (now_ns - src) * 1e-9

    def emit_event(self, kind: str, text: str, level: int = DiagnosticStatus.WARN) -> None:
        """A run event (stale input, fail-safe, recovery, ...): logged, published on ``/mrs/events`` and followed by
        a ``/diagnostics`` update (as diagnostic_updater's force_update); ``level`` as DiagnosticStatus (1 warning,
        2 error)."""
        level = level[0] if isinstance(level, bytes) else int(level)
        if level >= 2:
            self.get_logger().error(text)
        else:
            self.get_logger().warning(text)
        t_ns = time.time_ns()
        self.events.append({"t_ns": t_ns, "kind": kind, "event": text})
        status = DiagnosticStatus(level=bytes([level]), name=self.get_name(), message=text, hardware_id=kind,
                                  values=[KeyValue(key="wall_time_ns", value=str(t_ns))])
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = ros_io.stamp(t_ns * 1e-9)
        self.events_pub.publish(arr)
        self._publish_diagnostics()  # the node's status as the event leaves it, not up to a second later

    def fail(self, reason: str) -> None:
        """End the node's run with an error (exit code 2)."""
        self._error = reason
        self._state = NodeState.FAILED
        self.get_logger().error(reason)
        if not self.done.done():
            self.done.set_result(2)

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
            self._load_kernel()  # the kernel holds the gains it was built with
            self.get_logger().info(f"runtime parameters changed: {changes}")
        return SetParametersResult(successful=True)

    def _load_kernel(self) -> None:
        """The block's compiled step (and output) for a batch of one, compiled now (never on the realtime path)."""
        self._kernel = self._out_kernel = None
        if self.block is None:
            return
        self.block.prepare(self.h)
        if not kernels.ENABLED:
            return
        out_kernel = self.block.output_kernel(self.h) if self.feedthrough else None
        kernel = self.block.kernel(self.h)
        if kernel is None or (self.feedthrough and out_kernel is None):
            return
        ins = tuple(np.zeros(1) for _ in self.block_cls.INPUTS)
        loaded = []
        for k, outputs in ((out_kernel, self.feedthrough), (kernel, self.sampled)):
            if k is None:
                loaded.append(None)
                continue
            outs = tuple(np.zeros(1) for _ in outputs)
            fn = k.fn.compiled
            # compile (or load) for exactly these argument types by one call on the real state, then undo it
            saved = [(a, a.copy()) for a in _arrays(k.state) if a.flags.writeable]
            fn(k.state, ins, outs, self.h)
            for a, copy in saved:
                a[...] = copy
            loaded.append((fn, k.state, ins, outs))
        self._out_kernel, self._kernel = loaded

    # ----------------------------------------------------------------- wiring
    def connect(self) -> None:
        """Subscribe every input: in-process where a node of this process publishes it, else over DDS."""
        if self._connected:
            return
        self._connected = True
        q = ros_io.subscription_qos(self.mode)
        for t in self.inputs:
            self._subscribe(t, lambda v, s, t=t: self._on_input(t, v, s), q)
        if self.ROLE is Role.SOURCE and self.lockstep:
            self._subscribe(topics.CLOCK_TOPIC, lambda v, s: self._on_clock(), q)
        if self.realtime_schedule is not None and self.ROLE is Role.SOURCE:
            self._subscribe(SCHEDULE_TOPIC, self._on_schedule, ros_io.latched_qos())
        if self.lockstep and self.bus.is_internal(topics.CLOCK_TOPIC):
            self._follow_internal_clock()
        self._load_kernel()  # compiled (or loaded from numba's cache) before any node of the process runs
        self.get_logger().info("inputs connected; " + ("compiled kernels loaded" if self._kernel is not None
                                                       else "stepping with numpy"))

    def _subscribe(self, topic: str, callback, qos) -> None:
        """``topic`` (a block topic, or ``/clock`` and the schedule) in-process or over DDS (where rcl remaps it)."""
        graph_topic = self.wire.get(topic, topic)
        if self.bus.is_internal(graph_topic):
            self.bus.subscribe(graph_topic, self.get_name(), callback)
            return

        def on_dds(msg, callback=callback, topic=topic):
            callback(ros_io.to_value(msg), ros_io.source_ns(msg, self.lockstep))
        self.create_subscription(ros_io.msg_class(topic), topic, on_dds, qos)

    def _follow_internal_clock(self) -> None:
        """Sim time from the in-process ``/clock`` instead of a DDS subscription per node (rclpy's
        TimeSource subscribes over DDS: one delivery per node and step)."""
        source = self._time_source  # rclpy's TimeSource of this node
        if source._clock_sub is not None:
            self.destroy_subscription(source._clock_sub)
            source._clock_sub = None
        clock = self.get_clock()
        self.bus.subscribe(topics.CLOCK_TOPIC, self.get_name(),
                           lambda v, s: clock.set_ros_time_override(Time(nanoseconds=s)))

    # ----------------------------------------------------------------- inputs
    def _on_input(self, topic: str, value: float, source_ns: int | None) -> None:
        if (self._state is NodeState.WAITING and self.ROLE is Role.ELEMENT and not self.lockstep and self.enabled
                and not self._unmatched()):
            # realtime: the pacer runs (its samples arrive) before this element's own settle ended: join the run now,
            # or the steps until then are lost to it (a damper that misses its first steps chatters)
            self._start()
        if not (math.isfinite(value) and abs(value) <= INPUT_LIMIT):
            self.rejected += 1
            self.get_logger().warning(
                f"rejected {value!r} on '{topic}' (allowed: finite, |x| <= {INPUT_LIMIT:g}); "
                f"using last good value {self.held[topic]!r} ({self.rejected} rejected so far)",
                throttle_duration_sec=1.0)
            value = self.held[topic]
        self.held[topic] = value
        self._source_ns[topic] = source_ns if source_ns is not None else time.time_ns()
        if self._state is NodeState.RUNNING:
            self._live.add(topic)
        if self.lockstep:
            self.lockstep_schedule.push(topic, value)
            self._fire_ready()
        elif self._state is NodeState.RUNNING and self.ROLE is Role.ELEMENT and topic == self.inputs[0]:
            if self.bus.is_internal(self.wire[topic]):  # fire once the samples published with the trigger are in too
                self.bus.call_soon(self._fire_held)
            else:
                self._step(self.held, self.k)

    def _fire_held(self) -> None:
        if self._state is NodeState.RUNNING:
            self._step(self.held, self.k)

    def _on_clock(self) -> None:
        if self._state is NodeState.RUNNING:
            self._step({}, self.k)

    def _on_schedule(self, _value: float, t0_ns: int | None) -> None:
        """A source in another process than the pacer: the pacer's ``t0`` (wall clock, ns)."""
        if t0_ns is not None and not self.realtime_schedule.started:
            self.realtime_schedule.start(time.monotonic() - (time.time_ns() - t0_ns) * 1e-9)

    def _fire_ready(self) -> None:
        """Lockstep: publish the feedthrough groups of step k whose inputs are there, and fire the steps whose
        inputs are all there."""
        sched = self.lockstep_schedule
        while self._state is NodeState.RUNNING:
            for i, (outs, deps) in enumerate(self._groups):
                if i not in self._done and all(sched.queues[t] for t in deps):
                    values = {t: q[0] if q else self.held[t] for t, q in sched.queues.items()}
                    self._output(values, outs)
                    self._done.add(i)
            if self._final:
                if len(self._done) == len(self._groups):
                    self._finish()
                return
            if not sched.ready():
                return
            self._step(sched.pop(), self.k)

    # ----------------------------------------------------------------- stepping
    def tick(self, now: float) -> None:
        """Realtime pacer or source: run the steps due at ``now`` (monotonic) on the wall-clock schedule."""
        sched = self.realtime_schedule
        if self._state is not NodeState.RUNNING or not sched.started:
            return
        before = sched.k
        ks = sched.take(now)
        if sched.k > before:  # skipped: the schedule jumped forward
            self.block_skip(sched.k - before)
        for k in ks:
            sched.begin(k, time.monotonic())
            self._step(self.held, k)
            sched.end(k, time.monotonic())
            if self._state is not NodeState.RUNNING:
                return
        if sched.finished:
            self._finish()

    def block_skip(self, n: int) -> None:
        """Skipped steps: a source's record jumps with the schedule (same step index); a plant holds its state."""
        if self.ROLE is Role.SOURCE and self.block is not None:
            self.block.skip(n, self.h)
        self.k += n

    def _output(self, values: dict, outs: tuple[str, ...]) -> None:
        """Publish the feedthrough outputs ``outs`` of step k from ``values``, the inputs of step k."""
        filtered = self._inputs(values)
        out = self.output_block(filtered)
        if out is not None:
            self._publish({t: out[t] for t in outs}, time.time_ns(), self.k)

    def _step(self, values: dict, k: int) -> None:
        t_start = time.perf_counter()
        now_ns = time.time_ns()
        if self.k == 0 and not self.lockstep:  # start-up is not staleness: the initial tokens are as old as the run
            self._source_ns = {t: now_ns for t in self._source_ns}
        if self.lockstep:
            filtered = self._inputs(values)
        else:
            filtered = self._realtime_outputs(values)
        out = self.step_block(filtered)
        if out is None:
            return
        slow, every = self._slow
        if slow and (not every or (k + 1) % every == 0):
            _busy(slow)
        self.k += 1
        self._done.clear()
        self._publish(out, now_ns, self.k, clock=True)
        self.latency.append(time.perf_counter() - t_start)
        if not self.lockstep and self._live:
            self.input_ages.append(max(self.input_age(t, now_ns) for t in self._live))
        self._last_progress = time.monotonic()
        if self.ROLE is not Role.PACER:
            return
        last = (self.lockstep and self.lockstep_schedule.steps and self.k >= self.steps) or getattr(
            self.block, "finished", False)
        if last and self.lockstep and self._groups:
            self._final = True  # the feedthrough outputs of the last sample are still to come (_fire_ready)
        elif last:
            self._finish()

    def _realtime_outputs(self, values: dict) -> dict:
        """Realtime: publish the feedthrough outputs of this step from the held inputs, group by group; the
        pacer lets the in-process elements answer each group (e.g. the damper the plant's kinematics) before
        the next, and steps with their answers.  Returns the inputs to step with."""
        filtered = self._inputs(values)
        out = None
        for outs, _ in self._groups:
            out = self.output_block(filtered) if out is None else out
            if out is None:
                break
            self._publish({t: out[t] for t in outs}, time.time_ns(), self.k)
            if self.ROLE is Role.PACER:  # the answers change the held inputs: the next group is computed anew
                self.bus.drain()
                filtered, out = self.filter_inputs(dict(self.held)), None
        return filtered

    def _publish(self, out: dict, now_ns: int, k: int, clock: bool = False) -> None:
        """Publish outputs of sample ``k``: in-process to the process's subscribers, on DDS when something
        outside the process subscribes (or always, for a node on its own); with ``clock``, the pacer's
        ``/clock`` too.  Lockstep stamps are k h, realtime the step's wall time."""
        stamp_ns = int(round(k * self.h * 1e9)) if self.lockstep else now_ns
        bus, dds = self.bus, self._dds_out
        for topic, value in out.items():
            pub = self.pubs[topic]
            value = float(value[0])
            if not math.isfinite(value):  # never put a non-finite value on the wire (DESIGN 7)
                self.nonfinite_outputs += 1
                self.get_logger().error(f"block computed {value!r} for '{topic}' at step {self.k}: publishing the "
                                        f"last good value {self.published.get(topic, 0.0)!r} instead",
                                        throttle_duration_sec=1.0)
                value = self.published.get(topic, 0.0)
            self.published[topic] = value
            bus.publish(self._abs[topic], value, stamp_ns)
            if dds[topic]:
                pub.publish(ros_io.fill_msg(self._msgs[topic], value, stamp_ns, self.get_name()))
        if clock and self.clock_pub is not None:
            bus.publish(topics.CLOCK_TOPIC, k * self.h, stamp_ns)
            if dds[topics.CLOCK_TOPIC]:
                self.clock_pub.publish(ClockMsg(clock=ros_io.stamp(k * self.h)))

    def _finish(self) -> None:
        self._state = NodeState.FINISHED
        self._t_end = time.monotonic()
        for pub in [p for p in [*self.pubs.values(), self.clock_pub] if p is not None]:
            pub.wait_for_all_acked(rclpy.duration.Duration(seconds=self.timeout))
        self.get_logger().info(f"finished after {self.k} steps")
        if not self.done.done():
            self.done.set_result(0)

    # ----------------------------------------------------------------- supervision
    def _unmatched(self) -> list[str]:
        missing = []
        outputs = dict(self.pubs)
        if self.clock_pub is not None:
            outputs[topics.CLOCK_TOPIC] = self.clock_pub
        for topic, pub in outputs.items():
            topic = self.wire.get(topic, topic)
            want = self.peers.get(topics.absolute(topic), 1)
            have = pub.get_subscription_count() + self.bus.subscriber_count(topic)
            if have < want:
                missing.append(f"{topic} (subscribers {have}/{want})")
        clocked = self.ROLE is Role.SOURCE and self.lockstep
        for topic in [self.wire[t] for t in self.inputs] + ([topics.CLOCK_TOPIC] if clocked else []):
            if not self.bus.is_internal(topic) and self.count_publishers(topic) < 1:
                missing.append(f"{topic} (no publisher)")
        return missing

    def _watch_dds(self) -> None:
        """Which outputs have DDS subscribers (other processes, observers): a count costs ~4 us, so it is
        taken on the supervision timer, not per message."""
        outputs = {**self.pubs, **({topics.CLOCK_TOPIC: self.clock_pub} if self.clock_pub is not None else {})}
        self._dds_out = {t: p.get_subscription_count() > 0 for t, p in outputs.items()}

    def _supervise(self) -> None:
        self._watch_dds()
        if self._state in (NodeState.FINISHED, NodeState.FAILED) or not self.enabled:
            return
        now = time.monotonic()
        if self._state is NodeState.WAITING:
            missing = self._unmatched()
            if missing:
                if now - self._last_progress > max(self.timeout, PEER_WAIT_S):
                    self.fail(f"peers never matched: {', '.join(missing)}")
                return
            if self._matched_at is None:
                self._matched_at = now
            if now - self._matched_at >= self.settle:
                self._start()
            return
        if not self.lockstep:
            self._check_stale()  # also for an element whose every input has gone quiet (it does not step)
        elif now - self._last_progress > self.timeout:
            waiting = self.lockstep_schedule.waiting_for()
            if waiting and (self.lockstep_schedule.pending() or self.ROLE is Role.PACER):
                self.waiting = {self.wire[t]: sorted({i.node_name for i in
                                                      self.get_publishers_info_by_topic(self.wire[t])})
                                for t in waiting}
                detail = ", ".join(f"'{t}' from {', '.join(p) or 'no publisher'}" for t, p in self.waiting.items())
                self.fail(f"step {self.k} did not complete within {self.timeout} s: no message on {detail}")

    def _check_stale(self) -> None:
        """Realtime: report an input whose publisher went quiet (dead node, cut link) and its recovery."""
        now_ns = time.time_ns()
        for topic in self._live:
            if topic in self.SUPERVISED:
                continue
            age = self.input_age(topic, now_ns)
            if age > self.stale_s and topic not in self.stale_inputs:
                self.stale_inputs.add(topic)
                self.stale_events += 1
                self.emit_event("stale", f"input '{topic}' stale for {age * 1e3:.0f} ms (> {self.stale_s * 1e3:.0f} "
                                f"ms): holding its last value {self.held[topic]!r}", DiagnosticStatus.ERROR)
            elif age <= self.stale_s and topic in self.stale_inputs:
                self.stale_inputs.discard(topic)
                self.emit_event("recovered", f"input '{topic}' fresh again: recovered")

    def _start(self) -> None:
        self._watch_dds()
        self._state = NodeState.RUNNING
        self._t_start = time.monotonic()
        self._last_progress = self._t_start
        fresh = self.k == 0 and self._t0_outputs is not None
        out = self._t0_outputs if fresh else self.block.reset(self.block.params)  # a road's reset takes ~30 ms
        self._t0_outputs = None
        out = {t: np.asarray(v) for t, v in out.items() if not (self.lockstep and t in self.feedthrough)}
        if not fresh:
            self._load_kernel()  # on the reset block's state (compiled already: no compilation here)
        if self.lockstep and self.k == 0:
            for topic, value in self.tokens.items():  # the schedule's tokens on this node's inputs
                self.lockstep_schedule.push(topic, value)
        self._publish(out, time.time_ns(), self.k, clock=True)
        sched = self.realtime_schedule
        if self.schedule_pub is not None:  # the pacer owns the schedule; sources take its t0 (_on_schedule)
            sched.start(self._t_start + self.h)  # step 0 (t0 -> t0 + h) is due one step after the tokens
            t0_ns = time.time_ns() + int(round((sched.t0 - time.monotonic()) * 1e9))
            self.schedule_pub.publish(ClockMsg(clock=ros_io.stamp(t0_ns * 1e-9)))
            self.bus.publish(SCHEDULE_TOPIC, 0.0, t0_ns)
        self.get_logger().info("all peers matched; running")
        if self.lockstep:
            self._fire_ready()

    # ----------------------------------------------------------------- diagnostics and summary
    def schedule_counts(self) -> dict:
        """The realtime schedule's figures (pacer and sources), else the steps run."""
        if self.realtime_schedule is not None:
            return self.realtime_schedule.counts()
        return {"steps_run": self.k}

    def diagnostic_values(self) -> dict:
        """Key/values for ``/diagnostics``; subclasses may add their own."""
        lat = self.latency.values(last=1000) * 1e3 if len(self.latency) else np.zeros(1)  # the last second at 1 kHz
        now_ns = time.time_ns()
        ages = {f"input_age_ms.{t}": f"{self.input_age(t, now_ns) * 1e3:.3f}" for t in sorted(self._live)}
        values = {"mode": self.mode, "state": self._state.value, "steps": str(self.k),
                  "rejected_inputs": str(self.rejected), "stale_inputs": ",".join(sorted(self.stale_inputs)),
                  "stale_events": str(self.stale_events), "nonfinite_outputs": str(self.nonfinite_outputs),
                  "step_latency_p50_ms": f"{np.median(lat):.4f}", "step_latency_max_ms": f"{lat.max():.4f}",
                  **ages}
        if self.realtime_schedule is not None:
            values.update({k: (f"{v:.6f}" if isinstance(v, float) else str(v))
                           for k, v in self.realtime_schedule.counts().items()})
        return values

    def summary(self) -> dict:
        """The node's figures at the end of its run (``$MRS_SUMMARY_DIR/<node>.json``)."""
        lat = self.latency.values() * 1e3 if len(self.latency) else np.zeros(1)
        ages = self.input_ages.values() * 1e3 if len(self.input_ages) else np.zeros(1)
        out = {"node": self.get_name(), "role": self.ROLE.value, "mode": self.mode, "state": self._state.value,
               "steps": self.k, "error": self._error, "waiting": self._waiting(),
               "rejected_inputs": self.rejected, "nonfinite_outputs": self.nonfinite_outputs,
               "stale_events": self.stale_events, "compiled": self._kernel is not None,
               "step_cpu_us": float(np.mean(lat)) * 1e3,  # one thread: a step's wall time is its CPU time
               "step_latency_ms": {q: float(np.percentile(lat, p)) for q, p in (("p50", 50), ("p99", 99))}
               | {"max": float(lat.max())},
               "input_age_ms": {q: float(np.percentile(ages, p)) for q, p in (("p50", 50), ("p99", 99),
                                                                               ("p999", 99.9))}
               | {"max": float(ages.max())},
               "run_wall_s": ((self._t_end or time.monotonic()) - self._t_start
                              if self._t_start is not None else 0.0),
               "events": self.events, **self.schedule_counts()}
        sched = self.realtime_schedule
        if sched is not None and sched.start_lateness:
            late = sched.start_lateness.values() * 1e3
            out["start_lateness_ms"] = {"p50": float(np.percentile(late, 50)), "p99": float(np.percentile(late, 99)),
                                        "max": float(late.max())}
        return out

    def _waiting(self) -> dict[str, list[str]]:
        """Lockstep: the inputs (and their publishers, where the node timed out) it still waits for."""
        if self.waiting:
            return self.waiting
        if self.lockstep and self._state is NodeState.RUNNING:
            return {self.wire[t]: [] for t in self.lockstep_schedule.waiting_for()}
        return {}

    def on_exit(self) -> None:
        """Called once before the node is destroyed (interrupt, finish or failure): logs and writes the summary."""
        summary = self.summary()
        lat = summary["step_latency_ms"]
        self.get_logger().info(f"exit after {self.k} steps; step latency p50 {lat['p50']:.4f} p99 {lat['p99']:.4f} "
                               f"max {lat['max']:.4f} ms; " + ", ".join(f"{k} {summary[k]}" for k in (
                                   "late", "caught_up", "skipped") if k in summary))
        directory = os.environ.get("MRS_SUMMARY_DIR")
        if directory:
            path = pathlib.Path(directory) / f"{self.get_name()}.json"
            path.write_text(json.dumps(summary))

    def health(self) -> tuple[int, str]:
        """Diagnostic level and message; subclasses may report their own faults."""
        if self._error:
            return DiagnosticStatus.ERROR, self._error
        if self.stale_inputs:
            return DiagnosticStatus.WARN, f"stale input(s): {', '.join(sorted(self.stale_inputs))}"
        skipped = self.realtime_schedule.skipped if self.realtime_schedule is not None else 0
        level = DiagnosticStatus.WARN if self.rejected or skipped else DiagnosticStatus.OK
        return level, self._state.value

    def _publish_diagnostics(self) -> None:
        level, message = self.health()
        status = DiagnosticStatus(level=level, name=self.get_fully_qualified_name(), hardware_id=self.block_cls.NAME,
                                  message=message,
                                  values=[KeyValue(key=k, value=v) for k, v in self.diagnostic_values().items()])
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(arr)


def _arrays(state):
    """The arrays of a kernel's state tuple, nested tuples included."""
    for item in state:
        if isinstance(item, tuple):
            yield from _arrays(item)
        else:
            yield item


def _busy(seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def _parse_peer(text: str) -> tuple[str, int]:
    topic, _, count = text.partition("=")
    return topics.absolute(topic.strip()), int(count)


def _parse_token(text: str) -> tuple[str, float]:
    topic, _, value = text.partition("=")
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not math.isfinite(number):
        raise ParameterError(f"parameter 'lockstep.tokens': {text!r} is invalid; allowed: 'topic=value' with a "
                             "finite number")
    return topic.strip().lstrip("/"), number


def _groups(block_cls: type[Block], feedthrough: tuple[str, ...],
            inputs: tuple[str, ...]) -> list[tuple[tuple[str, ...], tuple[str, ...]]]:
    """The feedthrough outputs grouped by the ``inputs`` (those subscribed) they depend on, the groups needing fewer
    inputs first."""
    groups: dict[tuple[str, ...], list[str]] = {}
    for t in feedthrough:
        groups.setdefault(tuple(sorted(set(block_cls.depends_on(t)) & set(inputs))), []).append(t)
    return sorted(((tuple(outs), deps) for deps, outs in groups.items()), key=lambda g: len(g[1]))
