"""CDR (XCDR1, little endian) of the contract's fixed-layout messages, without message objects.

What rclpy's ``serialize_message`` gives for std_msgs/Float64, geometry_msgs/WrenchStamped
(force.z only, the rest zero), sensor_msgs/Imu (linear_acceleration.z only; orientation and angular
velocity marked "not provided", :func:`imu`) and rosgraph_msgs/Clock, byte for byte
(mr_runtime/test/test_cdr.py); the recorder uses it for samples that reach it intra-process, as plain floats.
"""

from __future__ import annotations

import struct

from mr_core import topics

_HEADER = b"\x00\x01\x00\x00"  # CDR_LE encapsulation
_F64 = struct.Struct("<d")
_TIME = struct.Struct("<iI")


def float64(value: float) -> bytes:
    return _HEADER + _F64.pack(value)


def clock(t_ns: int) -> bytes:
    return _HEADER + _TIME.pack(t_ns // 1_000_000_000, t_ns % 1_000_000_000)


def _std_header(t_ns: int, frame_id: str) -> bytes:
    """std_msgs/Header (stamp, frame_id with its NUL) and the padding that aligns the doubles after it to 8,
    counted from the end of the encapsulation header."""
    frame = frame_id.encode() + b"\x00"
    head = _TIME.pack(t_ns // 1_000_000_000, t_ns % 1_000_000_000) + struct.pack("<I", len(frame)) + frame
    return head + b"\x00" * (-len(head) % 8)


def wrench_stamped(force_z: float, t_ns: int, frame_id: str) -> bytes:
    return _HEADER + _std_header(t_ns, frame_id) + struct.pack("<6d", 0.0, 0.0, force_z, 0.0, 0.0, 0.0)


#: sensor_msgs/Imu up to linear_acceleration.z: orientation (0, 0, 0, 1; the Quaternion default) with
#: orientation_covariance[0] = -1 (not provided), angular_velocity 0 with angular_velocity_covariance[0] = -1,
#: linear_acceleration x, y = 0
_IMU_BEFORE_Z = struct.pack("<27d", 0.0, 0.0, 0.0, 1.0, -1.0, *[0.0] * 8, 0.0, 0.0, 0.0, -1.0, *[0.0] * 8, 0.0, 0.0)
_IMU_AFTER_Z = bytes(9 * 8)  # linear_acceleration_covariance all 0: "unknown"


def imu(accel_z: float, t_ns: int, frame_id: str) -> bytes:
    """sensor_msgs/Imu carrying the specific force ``accel_z`` [m/s^2] in linear_acceleration.z (REP 145)."""
    return _HEADER + _std_header(t_ns, frame_id) + _IMU_BEFORE_Z + _F64.pack(accel_z) + _IMU_AFTER_Z


def encode(topic: str, value: float, t_ns: int, frame_id: str) -> bytes:
    """The CDR of a contract topic's message carrying ``value`` (stamped ``t_ns`` where it has a header;
    ``/clock`` carries ``t_ns`` itself)."""
    typ = topics.msg_type(topic)
    if typ == topics.WRENCH:
        return wrench_stamped(value, t_ns, frame_id)
    if typ == topics.IMU:
        return imu(value, t_ns, frame_id)
    if typ == topics.CLOCK:
        return clock(t_ns)
    return float64(value)
