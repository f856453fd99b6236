"""rosbag2 bags (DESIGN 6): MCAP by default, with zstd-compressed chunks; sqlite3 on request.

Bags carry full message definitions (from the ROS 2 Jazzy type store) and a complete ``metadata.yaml``, so
``ros2 bag info``, Foxglove, PlotJuggler, ``rosbags`` and the ``mcap`` readers open them.  Log times are sim
time in lockstep (sample k of a topic at k h) and wall time in realtime.  Every bag carries its provenance
(``metadata``, str -> str: e.g. the scenario, seeds, version, command line) in ``metadata.yaml``'s
``custom_data`` and, in MCAP, in a Metadata record named ``mrs``; :func:`bag_provenance` reads it back.

MCAP bags are written by :mod:`mr_analysis.mcap_writer`: a recorder's messages one at a time
(:meth:`BagWriter.write_raw`), a whole run's histories as numpy arrays (:meth:`BagWriter.write_series`,
millions of messages per second).  :func:`read_bag` reads a bag of the contract's fixed-layout messages with
numpy (:mod:`mr_analysis.mcap_reader`) and any other rosbag2 bag (sqlite3, other types, a frame_id that
changes length, ``ros2 bag record`` output) message by message with ``rosbags``; both give the same result.
sqlite3 bags are written with ``rosbags``.
"""

from __future__ import annotations

import pathlib

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from mr_analysis import cdr_arrays, mcap_reader, rosbag2_metadata
from mr_analysis.mcap_records import COMPRESSIONS
from mr_analysis.mcap_writer import McapWriter, write_interleaved
from mr_core import topics

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
STORAGE = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
#: The MCAP Metadata record that holds a bag's provenance.
PROVENANCE_RECORD = "mrs"


def resolve_compression(storage: str, compression: str | None) -> str:
    """The chunk compression a bag gets (None: zstd for mcap, none for sqlite3), or ValueError."""
    if storage not in STORAGE:
        raise ValueError(f"storage {storage!r} is invalid; allowed: {', '.join(STORAGE)}")
    if compression is None:
        return "zstd" if storage == "mcap" else "none"
    if compression not in COMPRESSIONS or (storage == "sqlite3" and compression != "none"):
        raise ValueError(f"storage {storage!r} with compression {compression!r} is invalid; allowed: mcap with "
                         f"{', '.join(map(repr, COMPRESSIONS))} (chunk compression), sqlite3 with 'none'")
    return compression


class BagWriter:
    """Write contract topics (or any type of the type store) to a rosbag2 bag; use as a context manager.

    ``compression``: MCAP chunk compression "none", "zstd" or "lz4" (None: zstd for mcap, none for sqlite3).
    ``metadata``: the bag's provenance, str -> str (module docstring).
    """

    def __init__(self, path: str | pathlib.Path, storage: str = "mcap", compression: str | None = None,
                 metadata: dict[str, str] | None = None) -> None:
        self.compression = resolve_compression(storage, compression)
        self.metadata = dict(metadata or {})
        if not all(isinstance(k, str) and isinstance(v, str) for k, v in self.metadata.items()):
            raise TypeError("bag metadata must map str to str")
        self.storage = storage
        self.path = pathlib.Path(path)
        if self.path.exists():
            raise FileExistsError(f"bag '{self.path}' already exists; choose another path or remove it")
        self._mcap: McapWriter | None = None
        self._sqlite: Writer | None = None
        self._ids: dict[str, int] = {}  # topic (with its slash) -> channel or connection id
        self._types: dict[int, str] = {}  # id -> message type
        self._schemas: dict[str, int] = {}  # message type -> MCAP schema id
        self._conns: dict[int, object] = {}  # id -> rosbags connection (sqlite3)

    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def open(self) -> None:
        if self.storage == "sqlite3":
            self._sqlite = Writer(self.path, version=rosbag2_metadata.VERSION, storage_plugin=STORAGE["sqlite3"])
            for key, value in self.metadata.items():
                self._sqlite.set_custom_data(key, value)
            self._sqlite.open()
            return
        self.path.mkdir(mode=0o755, parents=True)
        self._mcap = McapWriter(self.path / f"{self.path.name}.mcap", COMPRESSIONS[self.compression])
        self._mcap.add_metadata(PROVENANCE_RECORD, self.metadata)

    def close(self) -> None:
        """Finish the bag: the MCAP summary and ``metadata.yaml``."""
        if self._sqlite is not None:
            self._sqlite.close()
            self._sqlite = None
        if self._mcap is None:
            return
        mcap, self._mcap = self._mcap, None
        mcap.close_chunk()
        info = rosbag2_metadata.bagfile_information(
            "mcap", f"{self.path.name}.mcap",
            [{"name": name, "type": self._types[cid], "type_description_hash": TYPESTORE.hash_rihs01(self._types[cid]),
              "message_count": mcap.counts[cid]} for name, cid in self._ids.items()],
            mcap.start_ns, mcap.end_ns, self.metadata)
        mcap.add_metadata("rosbag2", {"serialized_metadata": rosbag2_metadata.dump(info)})
        mcap.close()
        rosbag2_metadata.write(self.path, info)

    def connection(self, topic: str, msgtype: str | None = None) -> int:
        """Register ``topic`` (a contract topic, or any topic with its ``msgtype``); its channel id."""
        name = topics.absolute(topic)
        if name in self._ids:
            return self._ids[name]
        msgtype = msgtype or topics.msg_type(name)
        if self._sqlite is not None:
            conn = self._sqlite.add_connection(name, msgtype, typestore=TYPESTORE)
            cid = conn.id
            self._conns[cid] = conn
        else:
            sid = self._schemas.get(msgtype)
            if sid is None:
                msgdef, _ = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
                sid = self._schemas[msgtype] = self._mcap.add_schema(msgtype, "ros2msg", msgdef.encode())
            cid = self._mcap.add_channel(name, sid, "cdr", {"offered_qos_profiles": "[]",
                                                            "topic_type_hash": TYPESTORE.hash_rihs01(msgtype)})
        self._ids[name], self._types[cid] = cid, msgtype
        return cid

    def flush(self) -> None:
        """Put every message written so far on disk (MCAP: close the open chunk), so a recorder killed
        without warning loses only what arrived after its last flush (``mrs bag-repair`` recovers the rest)."""
        if self._mcap is not None:
            self._mcap.flush()

    def write_raw(self, topic: str, t_ns: int, data: bytes) -> None:
        """Write an already CDR-serialised message logged at ``t_ns`` [ns]."""
        cid = self.connection(topic)
        if self._mcap is not None:
            self._mcap.write(cid, int(t_ns), data)
        else:
            self._sqlite.write(self._conns[cid], int(t_ns), data)

    def write_series(self, series: dict[str, np.ndarray], h: float, frames: dict[str, str]) -> None:
        """Write histories (sample k of every topic at k h [s]), ordered by time as a recorder would.

        Every topic is a contract topic of fixed layout (Float64; WrenchStamped, Imu: the value is force.z,
        linear_acceleration.z, the header stamp the log time; Clock: the value [s] is its time) with one sample
        per step.  ``frames`` gives the header frame_id of stamped topics (the publishing node's name).
        """
        if not series:
            return
        ids = [self.connection(topic) for topic in series]
        values = [np.asarray(v, np.float64) for v in series.values()]
        n = len(values[0])
        if any(len(v) != n for v in values):
            raise ValueError(f"every topic needs one sample per step; lengths: {[len(v) for v in values]}")
        log_ns = np.rint(np.arange(n) * h * 1e9).astype(np.int64)
        payloads = {cid: cdr_arrays.encode(self._types[cid], v, log_ns, frames.get(topic, ""))
                    for cid, topic, v in zip(ids, series, values)}
        if self._mcap is not None:
            write_interleaved(self._mcap, payloads, log_ns)
            return
        raw = {cid: (p.tobytes(), p.dtype.itemsize) for cid, p in payloads.items()}
        for k, t in enumerate(log_ns.tolist()):
            for cid, (data, size) in raw.items():
                self._sqlite.write(self._conns[cid], t, data[k * size:(k + 1) * size])


def bag_provenance(path: str | pathlib.Path) -> dict[str, str]:
    """The provenance a bag carries (``metadata.yaml``'s ``custom_data``); empty for a bag without it."""
    custom = rosbag2_metadata.read(pathlib.Path(path)).get("custom_data") or {}
    return {str(k): str(v) for k, v in custom.items()}


def read_bag(path: str | pathlib.Path, with_types: bool = False):
    """Read the contract topics of a bag: ``{topic: (t_s, values)}`` (topic without slash).

    WrenchStamped gives ``force.z``, Imu ``linear_acceleration.z``, Clock its time in seconds; diagnostics are
    skipped.  With ``with_types`` also return ``{topic: msgtype}`` for every connection (diagnostics included).
    Bags of fixed-layout messages are read with numpy, any other message by message (module docstring).
    """
    path = pathlib.Path(path)
    if not (path / "metadata.yaml").is_file():
        raise FileNotFoundError(f"'{path}' is not a rosbag2 bag (no metadata.yaml)")
    info = rosbag2_metadata.read(path)
    out = mcap_reader.read_fixed(path, info)
    if out is None:
        out, types = read_bag_generic(path)
    else:
        types = {t["topic_metadata"]["name"].lstrip("/"): t["topic_metadata"]["type"]
                 for t in info["topics_with_message_count"]}
    return (out, types) if with_types else out


def read_bag_generic(path: pathlib.Path) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], dict[str, str]]:
    """:func:`read_bag` of any rosbag2 bag, message by message with ``rosbags``: (series, types)."""
    data: dict[str, tuple[list, list]] = {}
    types = {}
    with Reader(path) as reader:
        for conn in reader.connections:
            types[conn.topic.lstrip("/")] = conn.msgtype
        wanted = [c for c in reader.connections if c.msgtype != topics.DIAGNOSTICS]
        for conn, t_ns, raw in reader.messages(connections=wanted):
            msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
            if conn.msgtype == topics.WRENCH:
                value = msg.wrench.force.z
            elif conn.msgtype == topics.IMU:
                value = msg.linear_acceleration.z
            elif conn.msgtype == topics.CLOCK:
                value = msg.clock.sec + msg.clock.nanosec * 1e-9
            else:
                value = msg.data
            ts, vs = data.setdefault(conn.topic.lstrip("/"), ([], []))
            ts.append(t_ns * 1e-9)
            vs.append(value)
    return {k: (np.array(ts), np.array(vs)) for k, (ts, vs) in data.items()}, types
