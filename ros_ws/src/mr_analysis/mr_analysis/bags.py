"""rosbag2 bags (DESIGN 6) written and read with ``rosbags``: MCAP by default, sqlite3 on request.

Bags carry full message definitions (from the ROS 2 Jazzy type store), so ``ros2 bag info``,
Foxglove and PlotJuggler open them.  Log times are sim time in lockstep (sample k of a topic at
k h) and wall time in realtime.
"""

from __future__ import annotations

import pathlib

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from mr_core import topics

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
STORAGE = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}


class BagWriter:
    """Write contract topics to a rosbag2 bag; use as a context manager."""

    def __init__(self, path: str | pathlib.Path, storage: str = "mcap") -> None:
        if storage not in STORAGE:
            raise ValueError(f"storage {storage!r} is invalid; allowed: {', '.join(STORAGE)}")
        self.path = pathlib.Path(path)
        if self.path.exists():
            raise FileExistsError(f"bag '{self.path}' already exists; choose another path or remove it")
        self._writer = Writer(self.path, version=9, storage_plugin=STORAGE[storage])
        self._conns = {}
        self._open = False

    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def open(self) -> None:
        self._writer.open()
        self._open = True

    def close(self) -> None:
        if self._open:
            self._writer.close()
            self._open = False

    def connection(self, topic: str):
        name = topics.absolute(topic)
        conn = self._conns.get(name)
        if conn is None:
            conn = self._writer.add_connection(name, topics.msg_type(name), typestore=TYPESTORE)
            self._conns[name] = conn
        return conn

    def flush(self) -> None:
        """Put every message written so far on disk (MCAP: close the pending chunk), so a recorder killed
        without warning loses only what arrived after its last flush (``mrs bag-repair`` recovers the rest)."""
        storage = getattr(self._writer, "storage", None)
        if self._open and hasattr(storage, "close_chunk"):
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()

    def write_raw(self, topic: str, t_ns: int, data: bytes) -> None:
        """Write an already CDR-serialised message."""
        self._writer.write(self.connection(topic), int(t_ns), data)

    def write_series(self, series: dict[str, np.ndarray], h: float, frames: dict[str, str]) -> None:
        """Write histories (sample k of every topic at k h), ordered by time as a recorder would.

        ``frames`` gives the header frame_id of stamped topics (the publishing node's name).
        """
        for topic in series:
            self.connection(topic)
        n = len(next(iter(series.values())))
        msgs = {topic: _serializer(topic, frames.get(topic, "")) for topic in series}
        for k in range(n):
            t_ns = int(round(k * h * 1e9))
            for topic, values in series.items():
                self._writer.write(self._conns[topics.absolute(topic)], t_ns, msgs[topic](float(values[k]), t_ns))


def _serializer(topic: str, frame: str):
    """A function value, t_ns -> CDR bytes for the topic's message type."""
    typ = topics.msg_type(topic)
    cls = TYPESTORE.types
    Time = cls["builtin_interfaces/msg/Time"]
    if typ == topics.WRENCH:
        Header, Wrench = cls["std_msgs/msg/Header"], cls["geometry_msgs/msg/Wrench"]
        Vector3, WrenchStamped = cls["geometry_msgs/msg/Vector3"], cls["geometry_msgs/msg/WrenchStamped"]

        def wrench(value, t_ns):
            msg = WrenchStamped(
                header=Header(stamp=Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000), frame_id=frame),
                wrench=Wrench(force=Vector3(x=0.0, y=0.0, z=value), torque=Vector3(x=0.0, y=0.0, z=0.0)))
            return TYPESTORE.serialize_cdr(msg, typ)
        return wrench
    if typ == topics.CLOCK:
        Clock = cls[typ]

        def clock(value, t_ns):
            ns = int(round(value * 1e9))
            return TYPESTORE.serialize_cdr(Clock(clock=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)), typ)
        return clock
    Float64 = cls[typ]
    return lambda value, t_ns: TYPESTORE.serialize_cdr(Float64(data=value), typ)


def read_bag(path: str | pathlib.Path, with_types: bool = False):
    """Read the contract topics of a bag: ``{topic: (t_s, values)}`` (topic without slash).

    WrenchStamped gives ``force.z``, Clock its time in seconds.  With ``with_types`` also return
    ``{topic: msgtype}`` for every connection (diagnostics included).
    """
    path = pathlib.Path(path)
    if not (path / "metadata.yaml").is_file():
        raise FileNotFoundError(f"'{path}' is not a rosbag2 bag (no metadata.yaml)")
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
            elif conn.msgtype == topics.CLOCK:
                value = msg.clock.sec + msg.clock.nanosec * 1e-9
            else:
                value = msg.data
            ts, vs = data.setdefault(conn.topic.lstrip("/"), ([], []))
            ts.append(t_ns * 1e-9)
            vs.append(value)
    out = {k: (np.array(ts), np.array(vs)) for k, (ts, vs) in data.items()}
    return (out, types) if with_types else out
