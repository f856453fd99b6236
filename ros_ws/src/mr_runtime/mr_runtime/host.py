"""The process host: one executor, one thread, any set of the graph's nodes (DESIGN 4).

Every block node runs under a host, whether alone (``ros2 run`` of its own executable) or
composed with others in the graph container (``mr_bringup graph_container``).  The host loop is
that of ros2_control's controller manager: sleep until the absolute time of the next step of
the wall-clock schedule, run the steps that are due (sources, then the pacer), deliver what they
published in-process, and in between let the executor serve DDS (inputs from other processes,
parameter services, timers)::

    while running:
        drain the intra-process queue
        if a realtime step is due: tick the sources, then the pacer; drain
        else: executor.spin_once(until the next step is due)

A periodic rclpy timer is not used as the clock: measured here it loses ticks to wake-up jitter
(docs/performance.md), and a lost tick cannot be told from a late one.  Once the nodes are built
the garbage collector's long-lived objects are frozen (``gc.freeze``); young-generation collection
stays on, so memory does not grow.  Background threads (the recorder's bag writer) work while the
host waits (:data:`IDLE`), never during a step.  Elements (damper, controller) step when their trigger input
is delivered, within the same tick.
"""

from __future__ import annotations

import gc
import os
import sys
import threading
import time
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.task import Future

from mr_core.block import ParameterError
from mr_runtime.intra_process import IntraProcessBus
from mr_runtime.node_runtime import SetupError
from mr_runtime.schedule import Role

#: After this long draining the in-process queue, the executor gets a turn (timers, services, DDS).
DRAIN_SLICE_S = 0.005
#: A loop that is behind its schedule still serves one executor event this often (a ``spin_once`` with
#: nothing to do costs 75 us here, so not after every tick).
SERVE_EVERY_S = 2e-3

#: Set while the host waits for the next step: background threads of the process (the recorder's bag writer)
#: do their Python work then, so they never hold the GIL while a step runs.
IDLE = threading.Event()
IDLE.set()

#: The host waits on the executor until this long before a step is due, then sleeps the rest (measured here:
#: a 0.7 ms wait in ``spin_once`` returns 0.11 ms late at the median, 0.19 ms at p99; ``time.sleep`` 0.08 ms).
WAKE_EARLY_S = 2e-4


def make_executor():
    """rclpy's EventsExecutor (C++ event queue): several times cheaper per callback than the
    SingleThreadedExecutor, which ``MRS_EXECUTOR=single`` selects instead."""
    if os.environ.get("MRS_EXECUTOR", "events") == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor

    return EventsExecutor()


class Host:
    """Spins ``nodes`` (block nodes and any other rclpy nodes) on one executor with one intra-process bus."""

    def __init__(self, nodes: Sequence, bus: IntraProcessBus, executor=None) -> None:
        self.nodes = list(nodes)
        self.bus = bus
        self.executor = executor or make_executor()
        for node in self.nodes:
            self.executor.add_node(node)
        for node in self.nodes:
            if hasattr(node, "connect"):
                node.connect()
        # the pacer steps before the sources in each tick: it lets the in-process elements answer its feedthrough
        # outputs within its tick, and the road's next sample must not reach it before its step is done
        clocked = [n for n in self.nodes if getattr(n, "realtime_schedule", None) is not None]
        self.clocked = sorted(clocked, key=lambda n: n.ROLE is not Role.PACER)
        gc.collect()
        gc.freeze()  # start-up objects are never scanned again (a full collection here took 125 ms)

    def spin(self, finished: Callable[[], bool]) -> None:
        """Run until ``finished()`` or the context shuts down (SIGINT, SIGTERM)."""
        bus, executor, clocked = self.bus, self.executor, self.clocked
        if not clocked and not bus.subscribers:  # nothing to schedule, nothing in-process: the executor's own loop
            never = Future()
            while rclpy.ok() and not finished():
                executor.spin_until_future_complete(never, timeout_sec=0.05)
            return
        served = time.monotonic()
        while rclpy.ok() and not finished():
            if bus.pending():
                self._drain()
            due = self._next_due()
            now = time.monotonic()
            if due is not None and now >= due:
                for node in clocked:
                    node.tick(now)
                if now - served > SERVE_EVERY_S:  # behind its schedule, the loop still takes inputs from other
                    executor.spin_once(timeout_sec=0.0)  # processes, runs its timers and answers discovery
                    served = now
                continue
            if bus.pending():
                executor.spin_once(timeout_sec=0.0)
                continue
            wait = 0.05 if due is None else min(0.05, due - now - WAKE_EARLY_S)
            if wait > 0.0:
                IDLE.set()
                executor.spin_once(timeout_sec=wait)
                served = now
                if clocked:
                    IDLE.clear()
            else:  # the last stretch before a step: a plain sleep, which overshoots less than a wait on the executor
                time.sleep(max(0.0, due - now))

    def _drain(self) -> None:
        """Deliver queued samples for up to DRAIN_SLICE_S, then let the executor serve a few events."""
        bus = self.bus
        end = time.monotonic() + DRAIN_SLICE_S
        while bus.pending() and time.monotonic() < end:
            bus.drain(limit=64)
        if bus.pending():
            for _ in range(4):
                self.executor.spin_once(timeout_sec=0.0)

    def _next_due(self) -> float | None:
        due = [n.realtime_schedule.next_due() for n in self.clocked
               if n.running and n.realtime_schedule.started and not n.realtime_schedule.finished]
        return min(due) if due else None



def run(node_cls, name: str, args=None) -> int:
    """Entry point of every block node's own executable: the node alone under a host."""
    rclpy.init(args=args)
    code = 0
    node = None
    try:
        node = node_cls(name, bus=IntraProcessBus())
        Host([node], node.bus).spin(node.done.done)
        code = node.done.result() if node.done.done() else 0
    except (ParameterError, SetupError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # SIGINT/SIGTERM shut the context down while a callback (a diagnostics timer) was publishing: the
        # publish fails with the context gone, and the node is stopping anyway
    finally:
        if node is not None:
            node.on_exit()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code
