"""CDR (XCDR1, little endian) of the contract's fixed-layout messages, without message objects.

What rclpy's ``serialize_message`` gives for std_msgs/Float64, geometry_msgs/WrenchStamped
(force.z only, the rest zero) and rosgraph_msgs/Clock, byte for byte (mr_core/test/test_cdr.py);
the recorder uses it for samples that reach it intra-process, as plain floats.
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


def wrench_stamped(force_z: float, t_ns: int, frame_id: str) -> bytes:
    frame = frame_id.encode() + b"\x00"
    head = _TIME.pack(t_ns // 1_000_000_000, t_ns % 1_000_000_000) + struct.pack("<I", len(frame)) + frame
    pad = b"\x00" * (-len(head) % 8)  # the doubles align to 8 from the end of the encapsulation header
    return _HEADER + head + pad + struct.pack("<6d", 0.0, 0.0, force_z, 0.0, 0.0, 0.0)


def encode(topic: str, value: float, t_ns: int, frame_id: str) -> bytes:
    """The CDR of a contract topic's message carrying ``value`` (stamped ``t_ns`` where it has a header;
    ``/clock`` carries ``t_ns`` itself)."""
    typ = topics.msg_type(topic)
    if typ == topics.WRENCH:
        return wrench_stamped(value, t_ns, frame_id)
    if typ == topics.CLOCK:
        return clock(t_ns)
    return float64(value)
