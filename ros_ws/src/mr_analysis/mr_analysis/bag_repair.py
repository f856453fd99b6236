"""``mrs bag-repair``: recover a rosbag2 MCAP bag whose writer was killed (SIGKILL, power loss).

A recorder that dies without closing its bag leaves an MCAP file without its summary and footer
and no ``metadata.yaml``.  Every chunk it flushed is complete on disk (the recorder flushes every
``flush_s``), and the first chunk carries the schemas and channels.  This reads the file's
records in order (MCAP spec: magic, then ``opcode u8, length u64 LE, content``), keeps every
message of every complete chunk, stops at the first truncated record, and writes a new, complete
bag (``<bag>.repaired`` unless ``out`` is given) with the same topics, types and log times.
"""

from __future__ import annotations

import pathlib
import struct
from dataclasses import dataclass

from rosbags.rosbag2 import Writer
from rosbags.rosbag2.storage_mcap import decompress

from mr_analysis.bags import STORAGE, TYPESTORE

MAGIC = b"\x89MCAP0\r\n"
SCHEMA, CHANNEL, MESSAGE, CHUNK = 0x03, 0x04, 0x05, 0x06


@dataclass
class RepairReport:
    source: str
    repaired: str
    messages: int
    topics: dict[str, int]
    last_time_ns: int
    truncated_bytes: int

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def _string(buf: bytes, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    return buf[pos + 4:pos + 4 + n].decode(), pos + 4 + n


def _records(buf: bytes, start: int = 0):
    """(opcode, content) of every complete record from ``start``; the end offset last."""
    pos = start
    while pos + 9 <= len(buf):
        op, length = struct.unpack_from("<BQ", buf, pos)
        if pos + 9 + length > len(buf):
            break
        yield op, buf[pos + 9:pos + 9 + length]
        pos += 9 + length
    yield None, pos


def _chunk_records(content: bytes):
    size, crc = struct.unpack_from("<QI", content, 16)  # after the start and end times
    compression, pos = _string(content, 28)
    (length,) = struct.unpack_from("<Q", content, pos)
    body = decompress(content[pos + 8:pos + 8 + length], compression, size, crc)
    for op, rec in _records(body):
        if op is not None:
            yield op, rec


def repair(bag: str | pathlib.Path, out: str | pathlib.Path | None = None) -> RepairReport:
    """Rebuild a complete bag from the complete chunks of ``bag``'s MCAP file."""
    bag = pathlib.Path(bag)
    files = sorted(bag.glob("*.mcap")) if bag.is_dir() else []
    if len(files) != 1:
        raise FileNotFoundError(f"'{bag}' is not an MCAP bag directory (expected one .mcap file, found {len(files)})")
    buf = files[0].read_bytes()
    if not buf.startswith(MAGIC):
        raise ValueError(f"'{files[0]}' is not an MCAP file (bad magic)")
    out = pathlib.Path(out) if out else bag.with_name(bag.name + ".repaired")
    schemas, channels, messages = {}, {}, []
    end = len(MAGIC)
    for op, content in _records(buf, len(MAGIC)):
        if op is None:
            end = content
            break
        if op != CHUNK:
            continue
        for rop, rec in _chunk_records(content):
            if rop == SCHEMA:
                (sid,) = struct.unpack_from("<H", rec, 0)
                name, _ = _string(rec, 2)
                schemas[sid] = name
            elif rop == CHANNEL:
                cid, sid = struct.unpack_from("<HH", rec, 0)
                topic, _ = _string(rec, 4)
                channels[cid] = (topic, sid)
            elif rop == MESSAGE:
                cid, _seq, log_time, _pub = struct.unpack_from("<HIQQ", rec, 0)
                messages.append((cid, log_time, rec[22:]))
    if not channels:
        raise ValueError(f"'{files[0]}' holds no complete chunk: nothing to recover")
    writer = Writer(out, version=9, storage_plugin=STORAGE["mcap"])
    writer.open()
    conns = {cid: writer.add_connection(topic, schemas[sid], typestore=TYPESTORE)
             for cid, (topic, sid) in channels.items()}
    counts: dict[str, int] = {}
    for cid, t_ns, raw in sorted(messages, key=lambda m: m[1]):
        writer.write(conns[cid], t_ns, raw)
        counts[channels[cid][0]] = counts.get(channels[cid][0], 0) + 1
    writer.close()
    return RepairReport(source=str(bag), repaired=str(out), messages=len(messages), topics=counts,
                        last_time_ns=max((m[1] for m in messages), default=0), truncated_bytes=len(buf) - end)
