"""Intra-process delivery of the contract topics between nodes composed in one process (DESIGN 4).

The ROS 2 C++ stack has this as rclcpp's intra-process communication; rclpy has none, and over
Fast DDS a Float64 costs about 20 us to publish and 20 us per in-process subscriber to deliver
here (docs/performance.md), which alone fills one core at 1 kHz with the quarter car's 12
topics.  In a composed graph the container therefore gives every contract topic with a
publisher *and* a subscriber in the process a direct path: the publisher enqueues
``(value, stamp)``, and the host drains the queue in FIFO order on its one thread, so callbacks
never nest and the order of deliveries is that of publication.  The nodes keep their DDS
publishers: a sample still goes out on DDS whenever anything outside the process subscribes
(another node, ``ros2 topic echo``, a viewer).  Subscriptions to topics published outside the
process stay DDS subscriptions.  A topic with a publisher in the process is internal: a
message another process publishes on it reaches no node of the container (as in a monolithic
controller, internal links are not on the network; SECURITY.md).  A viewer that samples topics at a
rate of its own (the live view) *taps* them instead of subscribing: the tap holds each topic's latest sample,
updated on publication, with no delivery and no callback on the loop's thread.

Pure Python, no rclpy: tested on its own.
"""

from __future__ import annotations

import collections
from collections.abc import Callable

from mr_core.topics import absolute

#: A delivery: ``callback(value, stamp_ns)``, ``stamp_ns`` the publication's wall time (ns).
Callback = Callable[[float, int], None]


class IntraProcessBus:
    """Publishers and subscribers of one process, and the FIFO of pending deliveries."""

    def __init__(self) -> None:
        self.publishers: dict[str, str] = {}  # topic -> publishing node
        self.subscribers: dict[str, list[tuple[str, Callback]]] = collections.defaultdict(list)
        self._pending: collections.deque = collections.deque()
        self.taps: dict[str, list] = {}  # topic -> [value, stamp_ns, count] of its latest sample
        self.delivered = 0

    def advertise(self, topic: str, node: str) -> None:
        """``node`` publishes ``topic`` (one publisher per topic, as in the graph's contract)."""
        topic = absolute(topic)
        owner = self.publishers.setdefault(topic, node)
        if owner != node:
            raise ValueError(f"topic '{topic}' already has the publisher '{owner}' in this process; '{node}' "
                             "cannot publish it too")

    def is_internal(self, topic: str) -> bool:
        """True when a node of this process publishes ``topic``."""
        return absolute(topic) in self.publishers

    def subscribe(self, topic: str, node: str, callback: Callback) -> None:
        self.subscribers[absolute(topic)].append((node, callback))

    def tap(self, topic: str) -> list:
        """The cell ``[value, stamp_ns, count]`` that holds the latest sample published on ``topic`` (count: samples so
        far), updated on every publication; a tap is no subscriber (nothing is delivered, no peer waits for it)."""
        return self.taps.setdefault(absolute(topic), [0.0, 0, 0])

    def subscriber_count(self, topic: str) -> int:
        return len(self.subscribers.get(absolute(topic), ()))

    def publish(self, topic: str, value: float, stamp_ns: int) -> None:
        """Queue ``value`` for every subscriber of ``topic`` (its absolute name) in the process."""
        for _, callback in self.subscribers.get(topic, ()):
            self._pending.append((callback, value, stamp_ns))
        cell = self.taps.get(topic)
        if cell is not None:
            cell[0], cell[1], cell[2] = value, stamp_ns, cell[2] + 1

    def call_soon(self, fn: Callable[[], None]) -> None:
        """Queue ``fn()`` behind the deliveries pending now (a node that fires once the samples published with
        its trigger have all arrived)."""
        self._pending.append((lambda _v, _s: fn(), 0.0, 0))

    def pending(self) -> int:
        return len(self._pending)

    def drain(self, limit: int = 0) -> int:
        """Deliver queued samples (and those the deliveries publish), FIFO, at most ``limit`` (0: until
        none is left); return how many."""
        n = 0
        pending = self._pending
        while pending and (not limit or n < limit):
            callback, value, stamp_ns = pending.popleft()
            callback(value, stamp_ns)
            n += 1
        self.delivered += n
        return n
