"""Read the contract's fixed-layout topics of an indexed MCAP bag with numpy, without a message object.

:func:`read_fixed` takes the summary's Chunk Indexes, decompresses each chunk once (on a second thread, ahead of
the one being read), finds each channel's Message records through its Message Index and copies them as one
strided view (records evenly spaced, as ``BagWriter.write_series`` writes them) or a byte gather (any other
order, e.g. a recorder's) into one array per channel, whose fields are then checked and decoded at once.
It answers only when every message of every channel it reads has the fixed layout of its type
(:mod:`mr_analysis.cdr_arrays`: one payload size per channel, little-endian CDR, one frame_id length per
WrenchStamped or Imu channel) and the message indexes account for every message the Statistics count; otherwise it
returns None and the caller reads the bag message by message.  Diagnostics channels are skipped.  The result
is what the generic reader gives, in the same order: per topic, by log time, ties in file order.
"""

from __future__ import annotations

import pathlib
import struct
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from mr_analysis import cdr_arrays
from mr_analysis.mcap_records import (
    CHANNEL,
    CHUNK,
    CHUNK_INDEX,
    FOOTER,
    FOOTER_SIZE,
    MAGIC,
    MESSAGE,
    MESSAGE_HEAD,
    MESSAGE_INDEX,
    RECORD_HEAD,
    SCHEMA,
    STATISTICS,
    chunk_body,
    read_channel,
    read_schema,
    records,
)
from mr_core import topics

#: Fields of a Message record checked or read: (byte offset, dtype).
HEAD_FIELDS = {"op": (0, "u1"), "length": (1, "<u8"), "channel": (9, "<u2"), "log": (15, "<u8")}


class NotFixed(Exception):
    """The bag is not one :func:`read_fixed` reads (the reason in the message)."""


def _summary(buf: bytes) -> tuple[dict, dict, list, dict]:
    """Schemas {id: name}, channels {id: (topic, schema id, encoding)}, chunk indexes [(chunk start, {channel:
    message index offset})] in file order, and the Statistics' message count per channel."""
    if len(buf) < 2 * len(MAGIC) + FOOTER_SIZE or not buf.startswith(MAGIC) or not buf.endswith(MAGIC):
        raise NotFixed("not a complete MCAP file")
    footer = len(buf) - len(MAGIC) - FOOTER_SIZE
    op, _, summary_start = struct.unpack_from("<BQQ", buf, footer)
    if op != FOOTER or not summary_start:
        raise NotFixed("no summary")
    schemas, channels, chunks, counts = {}, {}, [], None
    for op, start, _ in records(buf, summary_start, footer):
        if op == SCHEMA:
            sid, schemas[sid] = read_schema(buf, start)
        elif op == CHANNEL:
            cid, sid, topic, encoding = read_channel(buf, start)
            channels[cid] = (topic, sid, encoding)
        elif op == CHUNK_INDEX:
            (chunk_start,) = struct.unpack_from("<Q", buf, start + 16)
            (n,) = struct.unpack_from("<I", buf, start + 32)
            chunks.append((chunk_start, dict(struct.iter_unpack("<HQ", buf[start + 36:start + 36 + n]))))
        elif op == STATISTICS:
            (n,) = struct.unpack_from("<I", buf, start + 42)
            counts = dict(struct.iter_unpack("<HQ", buf[start + 46:start + 46 + n]))
    if counts is None:
        raise NotFixed("no statistics")
    return schemas, channels, sorted(chunks), counts


def _records(body: np.ndarray, pos: np.ndarray, size: int) -> np.ndarray:
    """The ``size``-byte records at the byte positions ``pos`` of ``body``, in file order, as an array of raw
    bytes (numpy void): a strided view when they are evenly spaced, else a byte gather."""
    step = np.diff(pos)  # uint64: a step back wraps round to a huge one
    if len(step) and (step.min() != step.max() or step[0] == 0):
        pos = np.sort(pos)
        if int(pos[-1]) + size > len(body):
            raise NotFixed("a message index points past its chunk")
        return body[pos.astype(np.int64)[:, None] + np.arange(size)].view(f"V{size}")[:, 0]
    if int(pos[-1]) + size > len(body):
        raise NotFixed("a message index points past its chunk")
    stride = int(step[0]) if len(step) else size
    return np.ndarray((len(pos),), f"V{size}", buffer=body, offset=int(pos[0]), strides=(stride,))


class _Channel:
    """One channel's ``count`` Message records, read chunk by chunk into one array; their fixed payload layout is
    found at the first message."""

    def __init__(self, topic: str, msgtype: str, count: int) -> None:
        self.topic, self.msgtype, self.count = topic, msgtype, count
        self.dtype: np.dtype | None = None
        self.raw: np.ndarray | None = None  # the records' bytes, one numpy void per record
        self.n = 0

    def _layout(self, body: np.ndarray, at: int) -> np.dtype:
        """The record dtype (Message record fields and the payload's value fields) of the message at ``at``."""
        if at + MESSAGE_HEAD.size > len(body):
            raise NotFixed("a message index points past its chunk")
        size = int(body[at + 1:at + 9].view("<u8")[0]) - 22
        if at + MESSAGE_HEAD.size + size > len(body):
            raise NotFixed("a message record runs past its chunk")
        layout = cdr_arrays.value_fields(self.msgtype, size)
        if layout is not None and "frame_len" in layout:
            frame = at + MESSAGE_HEAD.size + layout["frame_len"][0]
            layout = cdr_arrays.value_fields(self.msgtype, size, int(body[frame:frame + 4].view("<u4")[0]))
            layout["frame_len"] = (12, "<u4")
        if layout is None:
            raise NotFixed(f"{self.topic}: a {self.msgtype} payload of {size} bytes")
        fields = {**HEAD_FIELDS, **{k: (MESSAGE_HEAD.size + o, t) for k, (o, t) in layout.items()}}
        return np.dtype({"names": list(fields), "formats": [t for _, t in fields.values()],
                         "offsets": [o for o, _ in fields.values()], "itemsize": MESSAGE_HEAD.size + size})

    def read(self, body: np.ndarray, pos: np.ndarray) -> None:
        if self.dtype is None:
            self.dtype = self._layout(body, int(pos[0]))
            self.raw = np.empty(self.count, f"V{self.dtype.itemsize}")
        if self.n + len(pos) > self.count:
            raise NotFixed(f"{self.topic}: more messages than the statistics count")
        self.raw[self.n:self.n + len(pos)] = _records(body, pos, self.dtype.itemsize)
        self.n += len(pos)

    def series(self, cid: int) -> tuple[np.ndarray, np.ndarray, int] | None:
        """(t [s], values, log time of the first message [ns]) by log time, ties in file order."""
        if self.n != self.count:
            raise NotFixed(f"{self.topic}: messages outside the message indexes")
        if self.raw is None:
            return None
        rec = self.raw.view(self.dtype)
        if not (np.all(rec["op"] == MESSAGE) and np.all(rec["channel"] == cid)
                and np.all(rec["length"] == rec.dtype.itemsize - MESSAGE_HEAD.size + 22)):
            raise NotFixed(f"{self.topic}: message records of another size or channel")
        if "frame_len" in rec.dtype.names and not np.all(rec["frame_len"] == rec["frame_len"][0]):
            raise NotFixed(f"{self.topic}: frame_ids of different lengths")
        values = cdr_arrays.decode(self.msgtype, {k: rec[k] for k in rec.dtype.names})
        if values is None:
            raise NotFixed(f"{self.topic}: not little-endian CDR")
        log = rec["log"]
        if np.any(np.diff(log.astype(np.int64)) < 0):
            order = np.argsort(log, kind="stable")
            log, values = log[order], values[order]
        return log * 1e-9, values, int(log[0])


def read_fixed(bag: pathlib.Path, info: dict) -> dict[str, tuple[np.ndarray, np.ndarray]] | None:
    """``{topic: (t [s], values)}`` of the MCAP bag ``bag`` (its ``metadata.yaml`` read as ``info``), or None if
    it is not a bag of fixed layouts (module docstring) or not one this reads (the generic reader then says
    what is wrong with it)."""
    if (info.get("storage_identifier") != "mcap" or len(info.get("relative_file_paths", ())) != 1
            or info.get("compression_mode")):
        return None
    wanted = {(t["topic_metadata"]["name"], t["topic_metadata"]["type"]) for t in info["topics_with_message_count"]}
    path = bag / pathlib.PurePath(info["relative_file_paths"][0]).name
    if not path.is_file():
        return None
    try:
        return _read(path.read_bytes(), wanted)
    except (NotFixed, ValueError, struct.error):  # ValueError: a chunk that does not decompress, a short buffer
        return None


def _read(buf: bytes, wanted: set[tuple[str, str]]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    schemas, channels, chunks, counts = _summary(buf)
    read: dict[int, _Channel] = {}
    for cid, (topic, sid, encoding) in channels.items():
        msgtype = schemas.get(sid, "")
        if (topic, msgtype) not in wanted or msgtype == topics.DIAGNOSTICS:
            continue
        if msgtype not in cdr_arrays.FIXED or encoding != "cdr":
            raise NotFixed(f"{topic}: {msgtype or 'no schema'} ({encoding})")
        read[cid] = _Channel(topic, msgtype, counts.get(cid, 0))
    if len({c.topic for c in read.values()}) != len(read):
        raise NotFixed("several channels of one topic")
    todo = [(start, mine) for start, index in chunks if (mine := {c: at for c, at in index.items() if c in read})]

    def decompress(chunk: tuple[int, dict]) -> np.ndarray:
        op, length = RECORD_HEAD.unpack_from(buf, chunk[0])
        if op != CHUNK:
            raise NotFixed("a chunk index points at no chunk")
        content = chunk[0] + RECORD_HEAD.size
        return np.frombuffer(chunk_body(buf, content, content + length), np.uint8)

    with ThreadPoolExecutor(1, thread_name_prefix="mcap-decompress") as pool:  # the next chunks while one is read
        for (_, mine), body in zip(todo, pool.map(decompress, todo)):
            for cid, at in mine.items():
                op, _, channel, n = struct.unpack_from("<BQHI", buf, at)
                if op != MESSAGE_INDEX or channel != cid:
                    raise NotFixed("a chunk index points at no message index")
                pos = np.frombuffer(buf, "<u8", count=n // 8, offset=at + 15)[1::2]
                if len(pos):
                    read[cid].read(body, pos)
    out = {cid: s for cid, c in read.items() if (s := c.series(cid)) is not None}
    first = sorted(out, key=lambda cid: out[cid][2])  # topics by their first message (ties: channel id)
    return {read[cid].topic.lstrip("/"): out[cid][:2] for cid in first}
