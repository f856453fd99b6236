"""Bags shaped like the ones ``ros2 bag record -a`` writes (ROS 2 Jazzy, rosbag2_storage_mcap), for tests.

There is no rosbag2 recorder on this machine (no ROS 2 command line on PyPI), so :func:`write_recorded_bag`
writes, with ``rosbags``, what the Jazzy recorder writes for a graph of damper topics (checked against the
rosbag2 sources, branch jazzy: ``rosbag2_storage_mcap/src/mcap_storage.cpp``, ``rosbag2_storage``'s
``yaml.hpp`` and ``qos.cpp``, and the recorded test bags under ``rosbag2_*/test/resources``):

* MCAP with profile ``ros2`` and library ``libmcap 1.3.0`` (the mcap_vendor of Jazzy), uncompressed chunks
  (the plugin's default), schemas of encoding ``ros2msg`` holding the full message definitions, one channel
  per topic with its ``offered_qos_profiles``, and the ``rosbag2`` metadata record;
* ``metadata.yaml`` version 9: ``ros_distro: jazzy``, ``custom_data`` (none), per topic ``type_description_hash``
  (RIHS01) and ``offered_qos_profiles`` as the version-9 list (``history: keep_last``, ``reliability:
  reliable``, ...), ``files`` with their start, duration and message count;
* topic names with their leading slash, and beside the data the topics every ROS 2 graph has and ``-a``
  records: ``/rosout`` (rcl_interfaces/msg/Log: each node's start-up lines), ``/parameter_events``
  (rcl_interfaces/msg/ParameterEvent: each node declaring its parameters) and the recorder's own
  ``/events/write_split`` (rosbag2_interfaces/msg/WriteSplitEvent, no message without a split);
* log times = receive times on the wall clock: sample k published at ``t0 + k h`` reaches the recorder
  after a latency of its own, independent per topic and message (a fixed per-topic transport delay plus
  exponential jitter), in order per topic; the WrenchStamped (Imu) header carries the publisher's sample time.

What differs from a real recording: the MCAP message's publish time equals its log time (rosbag2 writes the
publisher's source timestamp there), channels carry no ``topic_type_hash`` metadata entry, and messages are
never lost (a recorder that keeps up, reliable QoS).
"""

from __future__ import annotations

import pathlib
from io import BytesIO

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter, write_record, write_string
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from mr_core import topics as contract

WRITE_SPLIT = "rosbag2_interfaces/msg/WriteSplitEvent"
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
TYPESTORE.register(get_types_from_msg("string closed_file\nstring opened_file\nstring node_name", WRITE_SPLIT))
T = TYPESTORE.types
NEVER = QosTime(sec=9223372036, nsec=854775807)  # rmw's "infinite" duration, as the recorder writes it


def qos(depth: int, durability=QosDurability.VOLATILE, lifespan: QosTime = NEVER) -> Qos:
    return Qos(history=QosHistory.KEEP_LAST, depth=depth, reliability=QosReliability.RELIABLE, durability=durability,
               deadline=NEVER, lifespan=lifespan, liveliness=QosLiveliness.AUTOMATIC,
               liveliness_lease_duration=NEVER, avoid_ros_namespace_conventions=False)


class _JazzyMcap(McapWriter):
    """rosbags' MCAP writer with the header and the embedded metadata of rosbag2_storage_mcap on Jazzy."""

    def __init__(self, path, compression) -> None:
        super().__init__(path, compression)
        self.bio.seek(0)
        self.bio.truncate()
        self.bio.write(b"\x89MCAP\x30\r\n")
        rec = BytesIO()
        write_string(rec, "ros2")
        write_string(rec, "libmcap 1.3.0")
        write_record(self.bio, 0x01, rec)

    def close(self, version: int, metadata: str) -> None:
        super().close(version, metadata.replace("ros_distro: rosbags", "ros_distro: jazzy"))


class _JazzyWriter(Writer):
    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _JazzyMcap}


def _stamp(t_ns: int):
    return T["builtin_interfaces/msg/Time"](sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def _data_message(topic: str, value: float, t_ns: int, frame: str):
    if contract.msg_type(topic) == contract.WRENCH:
        vec = T["geometry_msgs/msg/Vector3"]
        return T["geometry_msgs/msg/WrenchStamped"](
            header=T["std_msgs/msg/Header"](stamp=_stamp(t_ns), frame_id=frame),
            wrench=T["geometry_msgs/msg/Wrench"](force=vec(x=0.0, y=0.0, z=value), torque=vec(x=0.0, y=0.0, z=0.0)))
    if contract.msg_type(topic) == contract.IMU:  # linear_acceleration.z only; the rest "not provided"
        vec, marked = T["geometry_msgs/msg/Vector3"], np.zeros(9)
        marked[0] = -1.0
        return T["sensor_msgs/msg/Imu"](
            header=T["std_msgs/msg/Header"](stamp=_stamp(t_ns), frame_id=frame),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0), orientation_covariance=marked,
            angular_velocity=vec(x=0.0, y=0.0, z=0.0), angular_velocity_covariance=marked.copy(),
            linear_acceleration=vec(x=0.0, y=0.0, z=value), linear_acceleration_covariance=np.zeros(9))
    return T["std_msgs/msg/Float64"](data=value)


def _startup_messages(nodes: list[str], t_ns: int) -> list[tuple[str, int, object]]:
    """What each node puts on /rosout and /parameter_events as it starts."""
    value = T["rcl_interfaces/msg/ParameterValue"]
    out = []
    for i, node in enumerate(nodes):
        t = t_ns + i * 3_000_000
        param = T["rcl_interfaces/msg/Parameter"](name="use_sim_time", value=value(
            type=1, bool_value=False, integer_value=0, double_value=0.0, string_value="",
            byte_array_value=np.zeros(0, np.uint8), bool_array_value=np.zeros(0, bool),
            integer_array_value=np.zeros(0, np.int64), double_array_value=np.zeros(0), string_array_value=[]))
        out.append(("/parameter_events", t, T["rcl_interfaces/msg/ParameterEvent"](
            stamp=_stamp(t), node=f"/{node}", new_parameters=[param], changed_parameters=[], deleted_parameters=[])))
        out.append(("/rosout", t + 1_000_000, T["rcl_interfaces/msg/Log"](
            stamp=_stamp(t + 1_000_000), level=20, name=node, msg=f"{node}: configured, waiting for peers",
            file="node_runtime.py", function="on_configure", line=120)))
    return out


def write_recorded_bag(path: str | pathlib.Path, series: dict[str, np.ndarray], h: float,
                       rng: np.random.Generator, frames: dict[str, str], t0_ns: int = 1_765_000_000_000_000_000,
                       latency_us: tuple[float, float] = (80.0, 400.0), jitter_us: float = 60.0,
                       lost: dict[str, list[int]] | None = None) -> pathlib.Path:
    """Write ``series`` (contract topics, sample k published at ``t0 + k h``) as ``ros2 bag record -a`` records it
    (module docstring); each topic's fixed latency is drawn from ``latency_us`` (us), its jitter is exponential
    with mean ``jitter_us``.  ``frames``: the header frame_id (publishing node) of stamped topics; ``lost``:
    topic -> the samples the recorder never received."""
    path = pathlib.Path(path)
    writer = _JazzyWriter(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    data_qos, conns = [qos(10)], {}
    for topic in series:
        name = contract.absolute(topic)
        conns[topic] = writer.add_connection(name, contract.msg_type(topic), typestore=TYPESTORE,
                                             offered_qos_profiles=data_qos)
    for name, typ, profile in (("/rosout", "rcl_interfaces/msg/Log", qos(1000, QosDurability.TRANSIENT_LOCAL,
                                                                         QosTime(sec=10, nsec=0))),
                               ("/parameter_events", "rcl_interfaces/msg/ParameterEvent", qos(1000)),
                               ("/events/write_split", WRITE_SPLIT, qos(1))):
        conns[name] = writer.add_connection(name, typ, typestore=TYPESTORE, offered_qos_profiles=[profile])
    nodes = sorted(set(frames.values()) | {"road", "plant"})
    messages = [(t, topic, msg) for topic, t, msg in _startup_messages(nodes, t0_ns - 50_000_000)]
    sample_ns = t0_ns + np.rint(np.arange(len(next(iter(series.values())))) * h * 1e9).astype(np.int64)
    for topic, values in series.items():
        delay = rng.uniform(*latency_us) * 1e3 + rng.exponential(jitter_us * 1e3, len(values))
        received = np.maximum.accumulate(sample_ns + np.rint(delay).astype(np.int64))  # in order per topic
        keep = np.ones(len(values), bool)
        keep[list((lost or {}).get(topic, ()))] = False
        messages += [(int(r), topic, _data_message(topic, float(v), int(s), frames.get(topic, "")))
                     for r, s, v in zip(received[keep], sample_ns[keep], np.asarray(values)[keep])]
    for t, topic, msg in sorted(messages, key=lambda m: m[0]):
        writer.write(conns[topic], t, TYPESTORE.serialize_cdr(msg, conns[topic].msgtype))
    writer.close()
    meta = path / "metadata.yaml"
    meta.write_text(meta.read_text().replace("ros_distro: rosbags", "ros_distro: jazzy"))
    return path
