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


def _without_padding(data: bytes, frame: str, doubles: int) -> bytes:
    """The bytes of a stamped message less the (uninitialised in rclpy) padding between frame_id and the doubles."""
    head = 4 + 8 + 4 + len(frame.encode()) + 1
    assert len(data) == 4 + head - 4 + (-(head - 4) % 8) + 8 * doubles
    return data[:head] + data[-8 * doubles:]


@pytest.mark.parametrize("value", [0.0, 9.80665, -19.6, 1e300, -0.0, 123.456])
@pytest.mark.parametrize("frame", ["", "s", "sensor", "sensors", "abcdefgh", "body_imu_link", "Δ"])
def test_imu_matches_rclpy(value, frame):
    """sensor_msgs/Imu: stamp, frame_id, linear_acceleration.z = value; orientation (the identity, the Quaternion
    default) and angular velocity "not provided" (element 0 of their covariances -1), linear_acceleration_covariance
    all 0 ("unknown"); frame_ids of every length modulo 8 (the doubles' alignment)."""
    import numpy as np
    from sensor_msgs.msg import Imu

    msg = Imu()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1_765_000_000, 999_999_999
    msg.header.frame_id = frame
    msg.orientation_covariance[0] = -1.0
    msg.angular_velocity_covariance[0] = -1.0
    msg.linear_acceleration.z = value
    t_ns = 1_765_000_000_999_999_999
    ours = cdr.encode("sensors/body_imu", value, t_ns, frame)
    assert ours == cdr.imu(value, t_ns, frame)
    theirs = serialization.serialize_message(msg)
    assert len(ours) == len(theirs)
    assert _without_padding(ours, frame, 37) == _without_padding(theirs, frame, 37)
    assert ours[16 + len(frame.encode()) + 1:-8 * 37].strip(b"\x00") == b""  # our padding is zero
    back = serialization.deserialize_message(ours, Imu)
    assert back == msg
    assert back.orientation.w == 1.0 and back.linear_acceleration.x == back.linear_acceleration.y == 0.0
    np.testing.assert_array_equal(back.linear_acceleration_covariance, np.zeros(9))


@pytest.mark.parametrize("frame", ["", "sensor", "abcdefgh"])
def test_ros_io_builds_the_imu_the_recorder_encodes(frame):
    """What a node publishes (ros_io.fill_msg into its reused message, ros_io.to_msg) serialises as cdr.imu, and
    reads back as its value and source stamp."""
    from sensor_msgs.msg import Imu

    from mr_runtime import ros_io

    assert ros_io.msg_class("sensors/body_imu") is Imu
    t_ns, value = 12_345_678_901, -9.81
    reused = ros_io.msg_class("sensors/body_imu")()
    for _ in range(2):
        filled = ros_io.fill_msg(reused, value, t_ns, frame)
        assert _without_padding(serialization.serialize_message(filled), frame, 37) == _without_padding(
            cdr.encode("sensors/body_imu", value, t_ns, frame), frame, 37)
    built = ros_io.to_msg("sensors/body_imu", value, t_ns * 1e-9, frame)
    assert built == filled
    assert ros_io.to_value(built) == value
    assert ros_io.source_ns(built, lockstep=False) == t_ns and ros_io.source_ns(built, lockstep=True) is None
