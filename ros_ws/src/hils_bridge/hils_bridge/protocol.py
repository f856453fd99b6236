"""MRHB protocol version 1: demand and measurement packets between the HILS bridge and a real-time I/O target.

Pure standard library, no rclpy.  ``PROTOCOL.md`` in this package is the normative specification for target
implementers (transport, sequence and timing rules, safe state, worked example).  Every packet is big-endian
with fixed sizes::

    offset  size  field
    0       4     magic b"MRHB"
    4       1     version = 1
    5       1     type: 1 DEMAND (bridge -> target), 2 MEASUREMENT (target -> bridge)
    6       2     flags: bit 0 AUTH; DEMAND only: bit 1 SAFE, bit 2 ESTOP, bit 3 RETRANSMIT
    8       4     seq (uint32), +1 per new packet of the sender
    12      8     stamp_ns (uint64), sender's monotonic clock
    20      4     payload_len: 16 (DEMAND) or 32 (MEASUREMENT)
    24      n     DEMAND: displacement, current (float64)
                  MEASUREMENT: ack_seq, status (uint32), displacement, force, current (float64)
    24+n    32    HMAC-SHA256(key, header + payload), present only with AUTH
    last    4     CRC-32 (zlib.crc32) of all preceding bytes

Values are in channel units (volts, or ADC counts after calibration).  :func:`decode` raises nothing but
:class:`ProtocolError`, whatever the bytes; receivers use :meth:`PacketCounters.decode`, which never raises and
counts the rejects per reason.
"""

from __future__ import annotations

import enum
import hmac
import math
import os
import struct
import zlib
from dataclasses import dataclass, field

PROTOCOL_VERSION = 1
MAGIC = b"MRHB"
DEMAND, MEASUREMENT = 1, 2
HEADER_SIZE, TAG_SIZE, CRC_SIZE = 24, 32, 4
MIN_KEY_LEN = 16
REASONS = ("short", "magic", "version", "type", "length", "crc", "auth", "noauth", "nonfinite")


class DemandFlag(enum.IntFlag):
    """Header flag bits.  AUTH applies to both packet types, the others to DEMAND only."""

    AUTH = 1  # a 32-byte HMAC-SHA256 tag follows the payload
    SAFE = 2  # target goes to its safe state: hold actuator position, fail-safe current
    ESTOP = 4  # emergency stop, latched by the target until it is reset there
    RETRANSMIT = 8  # same seq again after a timeout: answer with the cached measurement, do not step


class Status(enum.IntFlag):
    """MEASUREMENT status bits, set by the target."""

    STROKE_LIMIT = 0x1
    VELOCITY_LIMIT = 0x2
    FORCE_LIMIT = 0x4
    CURRENT_LIMIT = 0x8
    SAFE_STATE = 0x10  # target is in its safe state
    ESTOP = 0x20  # emergency stop latched
    DEMAND_STALE = 0x40  # target watchdog: no demand in time
    OVER_RANGE = 0x80  # an ADC channel saturated
    INTERLOCK = 0x100  # hardware interlock tripped


def describe(status: int) -> str:
    """Names of the set :class:`Status` bits joined by ``|``, undefined bits in hex; ``""`` for none."""
    names = [flag.name for flag in Status if status & flag]
    undefined = status & ~sum(Status)
    return "|".join(names + ([f"0x{undefined:x}"] if undefined else []))


@dataclass(frozen=True)
class Demand:
    """Bridge -> target: displacement and current demand in channel units; ``flags`` holds DemandFlag bits."""

    seq: int
    stamp_ns: int
    displacement: float
    current: float
    flags: int = 0


@dataclass(frozen=True)
class Measurement:
    """Target -> bridge: the answer to demand ``ack_seq``; ``status`` holds :class:`Status` bits."""

    seq: int
    stamp_ns: int
    ack_seq: int
    status: int
    displacement: float
    force: float
    current: float
    flags: int = 0


class ProtocolError(ValueError):
    """A packet rejected by :func:`decode`; ``reason`` is one of :data:`REASONS`, the message says the rest."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True)
class _Layout:
    """One packet type: its class, payload fields in wire order, their struct and the flag bits it defines."""

    name: str
    cls: type
    fields: tuple[str, ...]
    payload: struct.Struct
    flag_mask: int

    @property
    def codes(self) -> str:
        return self.payload.format[1:]


_HEADER = struct.Struct(">4sBBHIQI")
_CRC = struct.Struct(">I")
_UINT_BITS = {"I": 32, "Q": 64}
_LAYOUTS = {
    DEMAND: _Layout("DEMAND", Demand, ("displacement", "current"), struct.Struct(">dd"), sum(DemandFlag)),
    MEASUREMENT: _Layout("MEASUREMENT", Measurement, ("ack_seq", "status", "displacement", "force", "current"),
                         struct.Struct(">IIddd"), DemandFlag.AUTH),
}


def encode_demand(d: Demand, key: bytes | None = None) -> bytes:
    """DEMAND packet for ``d``; with a ``key`` the AUTH flag is set and the HMAC tag appended."""
    return _encode(DEMAND, d, key)


def encode_measurement(m: Measurement, key: bytes | None = None) -> bytes:
    """MEASUREMENT packet for ``m``; with a ``key`` the AUTH flag is set and the HMAC tag appended."""
    return _encode(MEASUREMENT, m, key)


def _encode(ptype: int, packet: Demand | Measurement, key: bytes | None) -> bytes:
    layout = _LAYOUTS[ptype]
    if not isinstance(packet, layout.cls):
        raise TypeError(f"expected a {layout.cls.__name__}, got {type(packet).__name__}")
    if packet.flags & ~layout.flag_mask:
        allowed = "|".join(flag.name for flag in DemandFlag if flag & layout.flag_mask)
        raise ValueError(f"{layout.name} flags 0x{packet.flags:x} set undefined bits; allowed are {allowed}")
    if packet.flags & DemandFlag.AUTH and key is None:
        raise ValueError("flags set AUTH but no key is given; pass the key (AUTH is then set automatically)")
    for name, code in (("seq", "I"), ("stamp_ns", "Q"), *zip(layout.fields, layout.codes)):
        _check_value(name, code, getattr(packet, name))
    flags = packet.flags | (DemandFlag.AUTH if key is not None else 0)
    payload = layout.payload.pack(*(getattr(packet, name) for name in layout.fields))
    body = _HEADER.pack(MAGIC, PROTOCOL_VERSION, ptype, flags, packet.seq, packet.stamp_ns, len(payload)) + payload
    if key is not None:
        body += _tag(key, body)
    return body + _CRC.pack(zlib.crc32(body))


def _check_value(name: str, code: str, value) -> None:
    """Refuse a value that its struct code (``d`` float64, ``I``/``Q`` unsigned int) cannot carry."""
    if code == "d":
        if not math.isfinite(value):
            raise ValueError(f"{name} = {value!r} is not finite; only finite float64 values can be sent")
    elif not isinstance(value, int) or not 0 <= value < 1 << _UINT_BITS[code]:
        bits = _UINT_BITS[code]
        raise ValueError(f"{name} = {value!r} is not a uint{bits}: an integer in 0 .. {(1 << bits) - 1}")


def _tag(key: bytes, data: bytes) -> bytes:
    return hmac.digest(key, data, "sha256")


def decode(packet: bytes, key: bytes | None = None, expect: int | None = None) -> Demand | Measurement:
    """Check and decode one packet; ``expect`` (DEMAND or MEASUREMENT) rejects the other type.

    With a ``key`` only packets with a valid HMAC tag are accepted, without one only packets without a tag.
    Raises :class:`ProtocolError` (and nothing else, for any bytes) on the first failed check, in the order
    short, crc, magic, version, type, length, auth/noauth, nonfinite.
    """
    n = len(packet)
    if n < HEADER_SIZE + CRC_SIZE:
        raise ProtocolError("short", f"packet of {n} bytes is shorter than the minimum {HEADER_SIZE + CRC_SIZE} "
                                     f"({HEADER_SIZE}-byte header + {CRC_SIZE}-byte CRC)")
    (crc,) = _CRC.unpack_from(packet, n - CRC_SIZE)
    computed = zlib.crc32(packet[:-CRC_SIZE])
    if crc != computed:
        raise ProtocolError("crc", f"CRC-32 trailer 0x{crc:08x} does not match 0x{computed:08x} computed over the "
                                   f"first {n - CRC_SIZE} bytes: corrupted or truncated packet")
    magic, version, ptype, flags, seq, stamp_ns, payload_len = _HEADER.unpack_from(packet)
    if magic != MAGIC:
        raise ProtocolError("magic", f"magic {magic!r} is not {MAGIC!r}: not an MRHB packet")
    if version != PROTOCOL_VERSION:
        raise ProtocolError("version", f"protocol version {version} is not supported; this receiver speaks "
                                       f"version {PROTOCOL_VERSION} only")
    accepted = [t for t in _LAYOUTS if expect in (None, t)]
    if ptype not in accepted:
        allowed = " or ".join(f"{t} ({_LAYOUTS[t].name})" for t in accepted)
        raise ProtocolError("type", f"packet type {ptype} is not accepted here; allowed: {allowed}")
    layout = _LAYOUTS[ptype]
    tag_len = TAG_SIZE if flags & DemandFlag.AUTH else 0
    size = HEADER_SIZE + layout.payload.size + tag_len + CRC_SIZE
    if payload_len != layout.payload.size or n != size:
        raise ProtocolError("length", f"{layout.name} packet of {n} bytes with payload_len {payload_len}; "
                                      f"expected payload_len {layout.payload.size} and {size} bytes "
                                      f"({HEADER_SIZE} header + payload + {tag_len} tag + {CRC_SIZE} CRC)")
    end = HEADER_SIZE + payload_len
    if key is None:
        if tag_len:
            raise ProtocolError("noauth", "packet is authenticated (AUTH flag, HMAC tag) but this receiver has no "
                                          "key to verify it; configure the shared key file on both sides")
    elif not tag_len:
        raise ProtocolError("auth", "packet has no HMAC tag (AUTH flag clear) but this receiver has a key and "
                                    "accepts authenticated packets only")
    elif not hmac.compare_digest(packet[end:end + TAG_SIZE], _tag(key, packet[:end])):
        raise ProtocolError("auth", "HMAC-SHA256 tag does not verify: different keys on the two sides, or a "
                                    "forged packet")
    values = dict(zip(layout.fields, layout.payload.unpack_from(packet, HEADER_SIZE)))
    bad = [f"{name}={values[name]!r}" for name, code in zip(layout.fields, layout.codes)
           if code == "d" and not math.isfinite(values[name])]
    if bad:
        raise ProtocolError("nonfinite", f"{layout.name} payload holds non-finite {', '.join(bad)}; only finite "
                                         f"float64 values are allowed")
    return layout.cls(seq=seq, stamp_ns=stamp_ns, flags=DemandFlag(flags & layout.flag_mask), **values)


@dataclass
class PacketCounters:
    """Receive diagnostics: packets accepted, rejects per reason and the message of the last reject."""

    ok: int = 0
    rejected: dict[str, int] = field(default_factory=lambda: dict.fromkeys(REASONS, 0))
    last_reject: str = ""

    @property
    def total_rejected(self) -> int:
        return sum(self.rejected.values())

    def decode(self, packet: bytes, key: bytes | None = None, expect: int | None = None
               ) -> Demand | Measurement | None:
        """:func:`decode`, but a rejected packet is counted and gives ``None``: receivers never raise."""
        try:
            result = decode(packet, key, expect)
        except ProtocolError as error:
            self.rejected[error.reason] = self.rejected.get(error.reason, 0) + 1
            self.last_reject = f"{error.reason}: {error}"
            return None
        self.ok += 1
        return result

    def as_dict(self) -> dict[str, int | str]:
        """Flat view for a diagnostics message: ok, rejected, rejected_<reason> and last_reject."""
        per_reason = {f"rejected_{reason}": count for reason, count in self.rejected.items()}
        return {"ok": self.ok, "rejected": self.total_rejected, **per_reason, "last_reject": self.last_reject}


def load_key(path: str | os.PathLike) -> bytes:
    """Shared HMAC key from a key file: its bytes without surrounding whitespace, at least 16 of them.

    A file accessible by group or others is refused (``chmod 600`` it), as is a shorter key.
    """
    with open(path, "rb") as file:
        mode = os.fstat(file.fileno()).st_mode
        if mode & 0o077:
            raise ValueError(f"key file {path} is accessible by group or others (mode {mode & 0o777:03o}); "
                             f"restrict it with: chmod 600 {path}")
        key = file.read().strip()
    if len(key) < MIN_KEY_LEN:
        raise ValueError(f"key file {path} holds a {len(key)}-byte key (surrounding whitespace stripped); at least "
                         f"{MIN_KEY_LEN} bytes are required, e.g. create one with: openssl rand -hex 32 > {path}")
    return key
