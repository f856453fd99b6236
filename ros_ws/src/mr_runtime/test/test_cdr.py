"""The recorder's CDR of in-process samples is what rclpy serialises (the same message back; rclpy leaves
alignment padding uninitialised, so the padding bytes are not compared)."""

import pytest

from mr_runtime import cdr

serialization = pytest.importorskip("rclpy.serialization")


@pytest.mark.parametrize("value", [0.0, -1.5, 1e300, 123.456])
@pytest.mark.parametrize("frame", ["", "damper", "controller", "abcdefg"])
def test_wrench_stamped_matches_rclpy(value, frame):
    from geometry_msgs.msg import WrenchStamped

    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345_678_901
    msg.header.frame_id = frame
    msg.wrench.force.z = value
    ours = cdr.encode("damper/force", value, 12_345_678_901, frame)
    theirs = serialization.serialize_message(msg)
    assert len(ours) == len(theirs)
    back = serialization.deserialize_message(ours, WrenchStamped)
    assert back == msg
    head = 4 + 8 + 4 + len(frame) + 1
    assert ours[:head] == theirs[:head] and ours[-48:] == theirs[-48:]


def test_float64_and_clock_match_rclpy():
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64

    assert cdr.encode("plant/body_velocity", -2.25, 5, "") == serialization.serialize_message(Float64(data=-2.25))
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = 3, 1_000_000
    assert cdr.encode("/clock", 0.0, 3_001_000_000, "") == serialization.serialize_message(msg)
