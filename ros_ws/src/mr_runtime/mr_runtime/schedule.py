"""The two exchange schedules of DESIGN 4, as plain objects (no rclpy, no DDS).

A block node owns one of them and asks it *when* to step; the node itself only moves messages.
Both are unit-tested in-process (``mr_core/test/test_schedule.py``).

:class:`LockstepSchedule`
    Synchronous dataflow: one FIFO per input topic; step k fires once every input holds its
    k-th message.  The pacer stops after ``steps`` steps.
:class:`RealtimeSchedule`
    Locked to the wall clock.  Step k is *due* at ``t0 + k h`` and its *deadline* is
    ``t0 + (k + 1) h``.  Words used the same way in code, JSON and docs:

    *late*
        a step that finishes after its deadline;
    *caught up*
        a step run back to back with the one before because its tick came too late (the
        node's inputs are held);
    *skipped*
        a step never run because the backlog exceeded ``max_catchup``: the schedule jumps
        forward (and a source's record with it, same step index), so simulated time never
        drifts from wall time.

    ``deadline_miss_rate`` = skipped / due.
"""

from __future__ import annotations

import collections
import enum
import math
from collections.abc import Iterable

import numpy as np


class Role(enum.Enum):
    """A node's place in the clocking of the graph (DESIGN 4)."""

    PACER = "pacer"  # steps on the schedule, publishes /clock in lockstep, ends the run
    SOURCE = "source"  # no inputs: steps on /clock (lockstep) or on the pacer's schedule (realtime)
    ELEMENT = "element"  # steps when its inputs are there (lockstep) or its trigger input arrives (realtime)


class NodeState(enum.Enum):
    """Life of a block node's run: waiting for its peers, running, then finished or failed."""

    WAITING = "waiting for peers"
    RUNNING = "running"
    FINISHED = "finished"
    FAILED = "failed"


class Samples:
    """The last ``size`` values of a per-step statistic in a preallocated array (its pages touched at creation),
    so a long realtime run's memory does not grow with its length."""

    def __init__(self, size: int = 1 << 18) -> None:
        self._buf = np.full(size, np.nan)
        self._n = 0

    def append(self, value: float) -> None:
        self._buf[self._n % self._buf.size] = value
        self._n += 1

    def __len__(self) -> int:
        return min(self._n, self._buf.size)

    def values(self, last: int | None = None) -> np.ndarray:
        """The kept values, oldest first (the ``last`` of them when given)."""
        n, size = self._n, self._buf.size
        kept = self._buf[:n] if n <= size else np.roll(self._buf, -(n % size))
        return kept[-last:] if last else kept


class LockstepSchedule:
    """Per-input FIFOs of a lockstep node: the k-th message on each input belongs to step k."""

    def __init__(self, inputs: Iterable[str], steps: int = 0) -> None:
        self.queues: dict[str, collections.deque] = {t: collections.deque() for t in inputs}
        self.steps = steps
        self.k = 0

    def push(self, topic: str, value: float) -> None:
        self.queues[topic].append(value)

    def ready(self) -> bool:
        """True when every input holds a message for the next step (never for a node without inputs)."""
        return bool(self.queues) and all(self.queues.values())

    def pop(self) -> dict[str, float]:
        """The inputs of the next step (call only when :meth:`ready`)."""
        return {t: q.popleft() for t, q in self.queues.items()}

    def advance(self) -> None:
        self.k += 1

    @property
    def finished(self) -> bool:
        return bool(self.steps) and self.k >= self.steps

    def waiting_for(self) -> list[str]:
        """Inputs that hold no message for the next step."""
        return [t for t, q in self.queues.items() if not q]

    def pending(self) -> bool:
        """True when some input holds a message that waits for the others."""
        return any(self.queues.values())


class RealtimeSchedule:
    """A wall-clock schedule: which steps are due now, and how each one went.

    Times are seconds on one monotonic clock (the caller's).  ``steps = 0`` runs until stopped.
    """

    def __init__(self, h: float, max_catchup: int, steps: int = 0) -> None:
        if not (h > 0 and math.isfinite(h)):
            raise ValueError(f"realtime schedule: h = {h!r} s; allowed: a finite step > 0")
        if max_catchup < 0:
            raise ValueError(f"realtime schedule: max_catchup = {max_catchup!r}; allowed: >= 0")
        self.h = h
        self.max_catchup = max_catchup
        self.steps = steps
        self.t0: float | None = None
        self.k = 0  # the next step to run
        self.run = 0
        self.late = 0
        self.caught_up = 0
        self.skipped = 0
        self.start_lateness = Samples()

    def start(self, t0: float) -> None:
        """Step 0 is due at ``t0``."""
        self.t0 = t0

    @property
    def started(self) -> bool:
        return self.t0 is not None

    def due_time(self, k: int) -> float:
        return self.t0 + k * self.h

    def next_due(self) -> float:
        """When the next step is due."""
        return self.due_time(self.k)

    def due(self, now: float) -> int:
        """Steps due by ``now`` that have not been run or skipped (the whole schedule once it is over)."""
        if self.t0 is None or now < self.t0:
            return 0
        last = int((now - self.t0) / self.h)
        if self.steps:
            last = min(last, self.steps - 1)
        return max(0, last + 1 - self.k)

    def take(self, now: float) -> list[int]:
        """The step indices to run now, in order; a backlog beyond ``max_catchup + 1`` is skipped first.

        The first returned step is on time or late; the others are *caught up*.
        """
        n = self.due(now)
        if n > self.max_catchup + 1:
            jump = n - (self.max_catchup + 1)
            self.skipped += jump
            self.k += jump
            n -= jump
        ks = list(range(self.k, self.k + n))
        self.caught_up += max(0, n - 1)
        return ks

    def begin(self, k: int, now: float) -> None:
        """Step ``k`` starts at ``now`` (its start lateness is recorded)."""
        self.start_lateness.append(now - self.due_time(k))

    def end(self, k: int, now: float) -> None:
        """Step ``k`` finished at ``now``."""
        self.run += 1
        self.k = k + 1
        if now > self.due_time(k + 1):
            self.late += 1

    @property
    def finished(self) -> bool:
        return bool(self.steps) and self.k >= self.steps

    @property
    def due_count(self) -> int:
        """Steps that have come due so far (run or skipped)."""
        return self.run + self.skipped

    def counts(self) -> dict[str, float]:
        """The schedule's figures: ``steps_due``, ``steps_run``, ``late``, ``caught_up``, ``skipped``,
        ``deadline_miss_rate`` (skipped / due)."""
        due = self.due_count
        return {"steps_due": due, "steps_run": self.run, "late": self.late, "caught_up": self.caught_up,
                "skipped": self.skipped, "deadline_miss_rate": self.skipped / due if due else 0.0}
