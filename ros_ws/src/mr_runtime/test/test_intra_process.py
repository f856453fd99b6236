"""The intra-process bus of composed graphs: FIFO delivery, no nesting, one publisher per topic."""

import pytest

from mr_runtime.intra_process import IntraProcessBus


def test_deliveries_are_queued_and_drained_in_publication_order():
    bus = IntraProcessBus()
    got = []
    bus.advertise("a/x", "p")
    bus.subscribe("/a/x", "s1", lambda v, s: got.append(("s1", v, s)))
    bus.subscribe("a/x", "s2", lambda v, s: got.append(("s2", v, s)))
    bus.publish("/a/x", 1.0, 10)
    bus.publish("/a/x", 2.0, 20)
    assert got == [] and bus.pending() == 4  # nothing runs inside publish
    assert bus.drain() == 4
    assert got == [("s1", 1.0, 10), ("s2", 1.0, 10), ("s1", 2.0, 20), ("s2", 2.0, 20)]
    assert bus.is_internal("a/x") and bus.is_internal("/a/x") and bus.subscriber_count("a/x") == 2


def test_a_delivery_that_publishes_does_not_nest():
    bus = IntraProcessBus()
    depth, seen = [0], []

    def relay(v, s):
        depth[0] += 1
        seen.append((v, depth[0]))
        if v < 5:
            bus.publish("/t", v + 1, s)
        depth[0] -= 1

    bus.subscribe("t", "n", relay)
    bus.publish("/t", 0.0, 0)
    bus.drain()
    assert [v for v, _ in seen] == [0, 1, 2, 3, 4, 5] and {d for _, d in seen} == {1}


def test_drain_limit_and_topics_without_subscribers():
    bus = IntraProcessBus()
    bus.publish("/nobody", 1.0, 0)
    assert bus.pending() == 0 and not bus.is_internal("nobody")
    bus.subscribe("t", "n", lambda v, s: None)
    for _ in range(5):
        bus.publish("/t", 1.0, 0)
    assert bus.drain(limit=2) == 2 and bus.pending() == 3


def test_second_publisher_of_a_topic_is_refused():
    bus = IntraProcessBus()
    bus.advertise("damper/force", "damper")
    bus.advertise("damper/force", "damper")  # the same node again is fine
    with pytest.raises(ValueError, match="already has the publisher 'damper'"):
        bus.advertise("/damper/force", "rogue")


def test_tap_holds_the_latest_sample_without_delivering():
    bus = IntraProcessBus()
    cell = bus.tap("plant/body_acceleration")
    assert cell == [0.0, 0, 0] and bus.tap("/plant/body_acceleration") is cell
    for k in range(3):
        bus.publish("/plant/body_acceleration", 0.5 * k, 1000 * k)
    assert cell == [1.0, 2000, 3]
    assert bus.pending() == 0 and bus.subscriber_count("plant/body_acceleration") == 0  # no delivery, no peer
