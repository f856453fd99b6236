"""MRHB protocol v1: round trips, every reject reason, bit flips, truncation, keys, fuzzing, the spec example."""

import math
import pathlib
import random
import struct
import zlib
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hils_bridge.protocol import (
    DEMAND,
    MEASUREMENT,
    REASONS,
    Demand,
    DemandFlag,
    Measurement,
    PacketCounters,
    ProtocolError,
    Status,
    decode,
    describe,
    encode_demand,
    encode_measurement,
    load_key,
)

KEY = b"0123456789abcdef0123456789abcdef"
DEMAND_0 = Demand(seq=7, stamp_ns=123_456_789, displacement=0.5, current=-1.25, flags=DemandFlag.SAFE)
MEAS_0 = Measurement(seq=9, stamp_ns=987_654_321, ack_seq=7, status=Status.SAFE_STATE | Status.OVER_RANGE,
                     displacement=0.49, force=-3.5, current=1.0)
ENCODE = {Demand: encode_demand, Measurement: encode_measurement}
SPEC = pathlib.Path(__file__).resolve().parents[1] / "PROTOCOL.md"


def _seal(body: bytes) -> bytes:
    return body + struct.pack(">I", zlib.crc32(body))


def _patch(packet: bytes, offset: int, data: bytes) -> bytes:
    """``packet`` with ``data`` written at ``offset`` and a recomputed CRC."""
    return _seal(packet[:offset] + data + packet[offset + len(data):-4])


def _reject(packet, key=None, expect=None) -> str:
    with pytest.raises(ProtocolError) as info:
        decode(packet, key, expect)
    assert str(info.value)
    return info.value.reason


@pytest.mark.parametrize("key", [None, KEY], ids=["plain", "auth"])
@pytest.mark.parametrize("packet", [DEMAND_0, MEAS_0], ids=["demand", "measurement"])
def test_round_trip(packet, key):
    wire = ENCODE[type(packet)](packet, key)
    size = {Demand: 44, Measurement: 60}[type(packet)] + (32 if key else 0)
    assert len(wire) == size
    expect = DEMAND if isinstance(packet, Demand) else MEASUREMENT
    for data in (wire, bytearray(wire), memoryview(wire)):
        back = decode(data, key, expect)
        assert back == replace(packet, flags=packet.flags | (DemandFlag.AUTH if key else 0))
    assert ENCODE[type(packet)](back, key) == wire


@settings(max_examples=300, deadline=None, database=None)
@given(seq=st.integers(0, 2**32 - 1), stamp=st.integers(0, 2**64 - 1), status=st.integers(0, 2**32 - 1),
       values=st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=3, max_size=3),
       flags=st.integers(0, 14), key=st.sampled_from([None, KEY]))
def test_round_trip_any_values(seq, stamp, status, values, flags, key):
    auth = DemandFlag.AUTH if key else 0
    d = Demand(seq, stamp, values[0], values[1], flags & ~1)
    assert decode(encode_demand(d, key), key) == Demand(seq, stamp, values[0], values[1], d.flags | auth)
    m = Measurement(seq, stamp, seq ^ 1, status, *values)
    assert decode(encode_measurement(m, key), key) == Measurement(seq, stamp, seq ^ 1, status, *values, auth)


PLAIN = encode_demand(DEMAND_0)
MEAS = encode_measurement(MEAS_0)
REJECTS = {
    "short-empty": (b"", None, None, "short"),
    "short-27": (PLAIN[:27], None, None, "short"),
    "crc": (PLAIN[:-1] + bytes([PLAIN[-1] ^ 1]), None, None, "crc"),
    "magic": (_patch(PLAIN, 0, b"MRHX"), None, None, "magic"),
    "version": (_patch(PLAIN, 4, b"\x02"), None, None, "version"),
    "type-unknown": (_patch(PLAIN, 5, b"\x03"), None, None, "type"),
    "type-expect-demand": (MEAS, None, DEMAND, "type"),
    "type-expect-measurement": (PLAIN, None, MEASUREMENT, "type"),
    "length-payload_len": (_patch(PLAIN, 20, struct.pack(">I", 32)), None, None, "length"),
    "length-extra-byte": (_seal(PLAIN[:-4] + b"\0"), None, None, "length"),
    "length-type-swapped": (_patch(MEAS, 5, b"\x01"), None, None, "length"),
    "length-auth-without-tag": (_patch(PLAIN, 6, b"\x00\x03"), KEY, None, "length"),
    "auth-missing": (PLAIN, KEY, None, "auth"),
    "auth-wrong-key": (encode_demand(DEMAND_0, KEY), KEY[::-1], None, "auth"),
    "auth-forged": (_patch(encode_demand(DEMAND_0, KEY), 24, struct.pack(">d", 0.6)), KEY, None, "auth"),
    "noauth": (encode_measurement(MEAS_0, KEY), None, None, "noauth"),
    "nonfinite-nan": (_patch(PLAIN, 24, struct.pack(">d", math.nan)), None, None, "nonfinite"),
    "nonfinite-inf": (_patch(MEAS, 40, struct.pack(">d", -math.inf)), None, MEASUREMENT, "nonfinite"),
}


@pytest.mark.parametrize("packet, key, expect, reason", REJECTS.values(), ids=REJECTS.keys())
def test_each_reject_reason(packet, key, expect, reason):
    assert _reject(packet, key, expect) == reason


def test_every_reason_is_covered_and_messages_explain():
    assert {case[-1] for case in REJECTS.values()} == set(REASONS)
    with pytest.raises(ProtocolError, match="version 1 only"):
        decode(REJECTS["version"][0])
    with pytest.raises(ProtocolError, match=r"allowed: 1 \(DEMAND\)$"):
        decode(MEAS, expect=DEMAND)
    with pytest.raises(ProtocolError, match="displacement=nan"):
        decode(REJECTS["nonfinite-nan"][0])


def test_reserved_flag_bits_are_ignored():
    assert decode(_patch(PLAIN, 6, b"\x80\x02")).flags == DemandFlag.SAFE
    assert decode(_patch(MEAS, 6, b"\x00\x0e")).flags == 0


@pytest.mark.parametrize("key", [None, KEY], ids=["plain", "auth"])
def test_any_single_bit_flip_is_rejected(key):
    wire = encode_measurement(MEAS_0, key)
    for bit in range(8 * len(wire)):
        flipped = bytearray(wire)
        flipped[bit // 8] ^= 1 << bit % 8
        assert _reject(bytes(flipped), key) == "crc", bit


def test_every_truncation_is_rejected():
    wire = encode_demand(DEMAND_0, KEY)
    for n in range(len(wire)):
        assert _reject(wire[:n], KEY) == ("short" if n < 28 else "crc"), n


BAD_ENCODE = {
    "nan": Demand(1, 0, math.nan, 0.0),
    "inf": Measurement(1, 0, 0, 0, 0.0, math.inf, 0.0),
    "seq-negative": Demand(-1, 0, 0.0, 0.0),
    "seq-too-big": Measurement(2**32, 0, 0, 0, 0.0, 0.0, 0.0),
    "stamp-too-big": Demand(0, 2**64, 0.0, 0.0),
    "ack_seq-too-big": Measurement(0, 0, 2**32, 0, 0.0, 0.0, 0.0),
    "status-negative": Measurement(0, 0, 0, -1, 0.0, 0.0, 0.0),
    "seq-float": Demand(1.0, 0, 0.0, 0.0),
    "demand-undefined-flag": Demand(0, 0, 0.0, 0.0, flags=0x10),
    "measurement-demand-flag": Measurement(0, 0, 0, 0, 0.0, 0.0, 0.0, flags=DemandFlag.SAFE),
    "auth-without-key": Demand(0, 0, 0.0, 0.0, flags=DemandFlag.AUTH),
}


@pytest.mark.parametrize("packet", BAD_ENCODE.values(), ids=BAD_ENCODE.keys())
def test_encoder_refuses(packet):
    with pytest.raises(ValueError) as info:
        ENCODE[type(packet)](packet)
    assert not isinstance(info.value, ProtocolError)


def test_encoder_type_check():
    with pytest.raises(TypeError, match="expected a Demand"):
        encode_demand(MEAS_0)


def test_describe():
    assert describe(0) == ""
    assert describe(Status.ESTOP) == "ESTOP"
    assert describe(Status.STROKE_LIMIT | Status.INTERLOCK) == "STROKE_LIMIT|INTERLOCK"
    assert describe(0x10 | 0x400) == "SAFE_STATE|0x400"


def test_load_key(tmp_path):
    path = tmp_path / "hils.key"
    path.write_bytes(b"  " + KEY + b"\n")
    path.chmod(0o600)
    assert load_key(path) == KEY
    assert load_key(str(path)) == KEY
    for mode in (0o640, 0o604, 0o620):
        path.chmod(mode)
        with pytest.raises(ValueError, match="chmod 600"):
            load_key(path)
    path.write_bytes(b"\t" + KEY[:15] + b"  \n")
    path.chmod(0o400)
    with pytest.raises(ValueError, match="15-byte key.*at least 16"):
        load_key(path)
    with pytest.raises(FileNotFoundError):
        load_key(tmp_path / "missing.key")


def test_counters():
    counters = PacketCounters()
    assert counters.decode(PLAIN, expect=DEMAND) == decode(PLAIN)
    assert counters.decode(PLAIN, KEY) is None
    assert counters.decode(b"junk") is None
    assert counters.decode(encode_demand(DEMAND_0, KEY), KEY[::-1]) is None
    assert (counters.ok, counters.total_rejected) == (1, 3)
    assert counters.rejected["auth"] == 2 and counters.rejected["short"] == 1
    diag = counters.as_dict()
    assert diag["ok"] == 1 and diag["rejected"] == 3 and diag["rejected_auth"] == 2 and diag["rejected_crc"] == 0
    assert set(diag) == {"ok", "rejected", "last_reject", *(f"rejected_{r}" for r in REASONS)}
    assert diag["last_reject"].startswith("auth: HMAC-SHA256 tag does not verify")


VALID = [encode_demand(DEMAND_0), encode_demand(DEMAND_0, KEY), MEAS, encode_measurement(MEAS_0, KEY)]


def _splice(packet: bytes, start: int, stop: int, insert: bytes, overwrite: bool, reseal: bool) -> bytes:
    """Mutate a valid packet: replace a slice (or overwrite in place), optionally with a valid CRC again."""
    start, stop = sorted((start % (len(packet) + 1), stop % (len(packet) + 1)))
    out = packet[:start] + insert + packet[start + len(insert) if overwrite else stop:]
    return _seal(out[:-4]) if reseal and len(out) >= 4 else out


PACKETS = st.one_of(
    st.binary(max_size=120),
    st.builds(_splice, st.sampled_from(VALID), st.integers(0, 100), st.integers(0, 100), st.binary(max_size=40),
              st.booleans(), st.booleans()),
)


@settings(max_examples=3000, deadline=None, database=None)
@given(packet=PACKETS, key=st.sampled_from([None, KEY]), expect=st.sampled_from([None, DEMAND, MEASUREMENT]))
def test_decode_never_crashes(packet, key, expect):
    try:
        result = decode(packet, key, expect)
    except ProtocolError as error:
        assert error.reason in REASONS
        result = None
    else:
        assert isinstance(result, (Demand, Measurement))
        assert decode(ENCODE[type(result)](result, key), key, expect) == result
    counters = PacketCounters()
    assert counters.decode(packet, key, expect) == result
    assert (counters.ok, counters.total_rejected) == ((0, 1) if result is None else (1, 0))


def test_mutation_fuzz_100k_never_crashes_and_counts_every_bad_packet():
    """100 000 mutated packets (bit flips, truncations, splices, random bytes, some resealed with a
    valid CRC so the later checks run): the receiver never raises and counts every packet."""
    rng = random.Random(5)
    counters = PacketCounters()
    n, bad = 100_000, 0
    for i in range(n):
        packet = bytearray(rng.choice(VALID))
        kind = i % 4
        if kind == 0:
            for _ in range(rng.randint(1, 4)):
                packet[rng.randrange(len(packet))] ^= 1 << rng.randrange(8)
        elif kind == 1:
            packet = packet[:rng.randrange(len(packet))]
        elif kind == 2:
            packet = bytearray(_splice(bytes(packet), rng.randrange(100), rng.randrange(100),
                                       rng.randbytes(rng.randrange(40)), rng.random() < 0.5, True))
        else:
            packet = bytearray(rng.randbytes(rng.randrange(120)))
        result = counters.decode(bytes(packet), rng.choice((None, KEY)), rng.choice((None, DEMAND, MEASUREMENT)))
        bad += result is None
    print(f"fuzz: {n} packets, {bad} rejected by reason {counters.rejected}, {counters.ok} accepted")
    assert counters.ok + counters.total_rejected == n and counters.total_rejected == bad
    assert bad > 0.95 * n and all(counters.rejected[r] > 0 for r in ("short", "crc", "length", "auth", "noauth"))


def test_worked_example_matches_spec():
    block = SPEC.read_text().split("<!-- example-demand -->")[1]
    dump = bytes.fromhex("".join(line.split(None, 1)[1] for line in block.splitlines() if line.startswith("0x")))
    assert dump == encode_demand(Demand(seq=1, stamp_ns=1000, displacement=0.5, current=1.0))
    assert decode(dump) == Demand(1, 1000, 0.5, 1.0)
