"""The contract's fixed-layout CDR messages as numpy structured arrays: one row per message.

XCDR1 little endian (encapsulation header ``00 01 00 00``), byte for byte what
``TYPESTORE.serialize_cdr`` and rclpy give (tests/test_bags_fast.py):

* std_msgs/Float64: header, ``float64 data`` (12 bytes);
* rosgraph_msgs/Clock: header, ``int32 sec``, ``uint32 nanosec`` (12 bytes);
* geometry_msgs/WrenchStamped: header, stamp (sec, nanosec), ``frame_id`` (uint32 length with the NUL, the bytes,
  the NUL), zero padding to 8-byte alignment counted from the end of the encapsulation header, then force x, y, z
  and torque x, y, z (float64).  Only ``force.z`` carries a value; its size depends on the frame_id's length.
* sensor_msgs/Imu: the same header, frame_id and padding, then 37 float64: orientation x, y, z, w (0, 0, 0, 1),
  orientation_covariance (9; element 0 is -1, "not provided"), angular_velocity (3, zero),
  angular_velocity_covariance (9; element 0 is -1), linear_acceleration (3) and linear_acceleration_covariance
  (9, zero: "unknown").  Only ``linear_acceleration.z`` (the specific force, REP 145) carries a value.

Times are integer nanoseconds (int64); sec = t // 1e9 and nanosec = t % 1e9 (floor division, as the messages hold
them).
"""

from __future__ import annotations

import numpy as np

from mr_core import topics

#: The encapsulation header 00 01 00 00 (CDR_LE) read as a little-endian uint32.
CDR_LE = 0x100
ENCAP = 4  # bytes of the encapsulation header
NS = 1_000_000_000
FIXED = frozenset({topics.FLOAT64, topics.CLOCK, topics.WRENCH, topics.IMU})
#: stamped types (std_msgs/Header first): the value field, and the float64s after the header
STAMPED = {topics.WRENCH: "force_z", topics.IMU: "accel_z"}
IMU_DOUBLES = 4 + 9 + 3 + 9 + 3 + 9


def _after_header(frame_bytes: int) -> int:
    """Byte offset of the first float64 after a std_msgs/Header whose frame_id takes ``frame_bytes`` (NUL
    included): aligned to 8 counted from the end of the encapsulation header."""
    head = 8 + 4 + frame_bytes  # stamp, string length, string
    return ENCAP + head + (-head % 8)


def _wrench_force_z(frame_bytes: int) -> int:
    """Byte offset of force.z in a WrenchStamped whose frame_id takes ``frame_bytes`` (NUL included)."""
    return _after_header(frame_bytes) + 16


def _imu_accel_z(frame_bytes: int) -> int:
    """Byte offset of linear_acceleration.z in an Imu whose frame_id takes ``frame_bytes`` (NUL included)."""
    return _after_header(frame_bytes) + (4 + 9 + 3 + 9 + 2) * 8


def _value_at(msgtype: str, frame_bytes: int) -> tuple[int, int]:
    """(byte offset of the value, payload size) of a stamped type with this frame_id length."""
    if msgtype == topics.WRENCH:
        z = _wrench_force_z(frame_bytes)
        return z, z + 32
    z = _imu_accel_z(frame_bytes)
    return z, _after_header(frame_bytes) + IMU_DOUBLES * 8


def payload_dtype(msgtype: str, frame: str = "") -> np.dtype:
    """The packed structured dtype of one message of ``msgtype`` (a WrenchStamped, an Imu: with this frame_id)."""
    if msgtype == topics.FLOAT64:
        return np.dtype([("encap", "<u4"), ("data", "<f8")])
    if msgtype == topics.CLOCK:
        return np.dtype([("encap", "<u4"), ("sec", "<i4"), ("nanosec", "<u4")])
    if msgtype == topics.WRENCH:
        n = len(frame.encode()) + 1
        z = _wrench_force_z(n)
        return np.dtype({"names": ["encap", "sec", "nanosec", "frame_len", "frame", "force", "torque"],
                         "formats": ["<u4", "<i4", "<u4", "<u4", f"S{n}", ("<f8", 3), ("<f8", 3)],
                         "offsets": [0, 4, 8, 12, 16, z - 16, z + 8], "itemsize": z + 32})
    if msgtype == topics.IMU:
        n = len(frame.encode()) + 1
        d = _after_header(n)
        names = ["orientation", "orientation_covariance", "angular_velocity", "angular_velocity_covariance",
                 "linear_acceleration", "linear_acceleration_covariance"]
        sizes = [4, 9, 3, 9, 3, 9]
        offsets = d + 8 * np.concatenate([[0], np.cumsum(sizes[:-1])])
        return np.dtype({"names": ["encap", "sec", "nanosec", "frame_len", "frame", *names],
                         "formats": ["<u4", "<i4", "<u4", "<u4", f"S{n}", *[("<f8", k) for k in sizes]],
                         "offsets": [0, 4, 8, 12, 16, *offsets.tolist()], "itemsize": d + IMU_DOUBLES * 8})
    raise KeyError(f"{msgtype} has no fixed CDR layout here; fixed: {', '.join(sorted(FIXED))}")


def encode(msgtype: str, values: np.ndarray, stamp_ns: np.ndarray, frame: str = "") -> np.ndarray:
    """The messages carrying ``values`` (Float64 data; WrenchStamped force.z, Imu linear_acceleration.z stamped
    ``stamp_ns``; a Clock carries ``values`` [s] as its time, rounded to the ns) as a structured array of
    :func:`payload_dtype`."""
    out = np.zeros(len(values), payload_dtype(msgtype, frame))
    out["encap"] = CDR_LE
    if msgtype == topics.FLOAT64:
        out["data"] = values
        return out
    ns = np.rint(np.asarray(values, np.float64) * 1e9).astype(np.int64) if msgtype == topics.CLOCK else stamp_ns
    out["sec"], out["nanosec"] = ns // NS, ns % NS
    if msgtype in STAMPED:
        out["frame_len"] = len(frame.encode()) + 1
        out["frame"] = frame.encode()
    if msgtype == topics.WRENCH:
        out["force"][:, 2] = values
    elif msgtype == topics.IMU:
        out["orientation"][:, 3] = 1.0  # the identity quaternion, geometry_msgs/Quaternion's default
        out["orientation_covariance"][:, 0] = -1.0  # not provided
        out["angular_velocity_covariance"][:, 0] = -1.0  # not provided
        out["linear_acceleration"][:, 2] = values
    return out


def value_fields(msgtype: str, size: int, frame_len: int | None = None) -> dict[str, tuple[int, str]] | None:
    """Where a payload of ``size`` bytes keeps what :func:`decode` needs: ``{name: (byte offset, dtype)}``, or None
    if no fixed layout of ``msgtype`` has that size.  A WrenchStamped (an Imu) needs its frame_id length (NUL
    included, the uint32 at byte 12) to place force.z (linear_acceleration.z); without it only that field is asked
    for."""
    if msgtype == topics.FLOAT64 and size == 12:
        return {"encap": (0, "<u4"), "data": (4, "<f8")}
    if msgtype == topics.CLOCK and size == 12:
        return {"encap": (0, "<u4"), "sec": (4, "<i4"), "nanosec": (8, "<u4")}
    if msgtype in STAMPED and size >= _value_at(msgtype, 1)[1]:
        if frame_len is None:
            return {"frame_len": (12, "<u4")}
        z, total = _value_at(msgtype, frame_len)
        if total == size:
            return {"encap": (0, "<u4"), STAMPED[msgtype]: (z, "<f8")}
    return None


def decode(msgtype: str, fields: dict[str, np.ndarray]) -> np.ndarray | None:
    """The value of each message (Float64 data, WrenchStamped force.z, Imu linear_acceleration.z, Clock time [s])
    from the fields of :func:`value_fields`, or None if any message is not little-endian CDR."""
    if not np.all(fields["encap"] == CDR_LE):
        return None
    if msgtype == topics.CLOCK:
        return fields["sec"] + fields["nanosec"] * 1e-9
    return fields[STAMPED.get(msgtype, "data")].astype(np.float64)
