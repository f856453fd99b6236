"""Bags written and read at the speed of the engine (mr_analysis.bags): the numpy MCAP writer and reader.

Must show: the fast path's CDR is ``TYPESTORE.serialize_cdr``'s, byte for byte; its bags (zstd, lz4, none)
decode message by message, identically, with ``rosbags`` and with ``mcap`` + ``mcap-ros2-support`` (CRCs
checked, seeking and streaming readers); ``read_bag`` gives the same for every compression and equals the
generic reader; the recorder's path (``write_raw``, flushes, diagnostics) reads the same way and
``bag_repair`` rebuilds a killed recorder's compressed bag with its provenance; foreign bags (a frame_id that
changes length, sqlite3) fall back and still read; the provenance round-trips; bad options are refused by name.
"""

from __future__ import annotations

import pathlib
import shutil

import numpy as np
import pytest
import yaml
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

from mr_analysis import bag_repair, cdr_arrays, mcap_reader, mcap_writer, rosbag2_metadata
from mr_analysis.bags import TYPESTORE, BagWriter, bag_provenance, read_bag, read_bag_generic
from mr_analysis.signals import read_signals
from mr_core import topics
from mr_runtime import cdr

T = TYPESTORE.types
H = 1e-3
N = 700
RNG = np.random.default_rng(7)
SERIES = {"road/displacement": RNG.standard_normal(N), "plant/body_acceleration": 1e6 * RNG.standard_normal(N),
          "damper/force": 1e3 * RNG.standard_normal(N), "plant/tyre_force": RNG.standard_normal(N),
          "sensors/body_imu": 9.80665 + 3.0 * RNG.standard_normal(N), "/clock": np.arange(N) * H}
FRAMES = {"damper/force": "damper", "plant/tyre_force": "plant_quarter_car", "sensors/body_imu": "car_sensors"}
#: a contract topic of each data type (the recorder's encoder takes the type from the topic)
TOPIC_OF = {topics.FLOAT64: "road/velocity", topics.WRENCH: "damper/force", topics.IMU: "sensors/body_imu"}
META = {"scenario_yaml": "graph:\n  h: 0.001\n", "seeds": "[1, 2]", "command": "mrs sim quarter_car_onoff",
        "version": "0.1.0", "commit": "abc123", "parameters": "{}", "unicode": "Δt = 1 ms"}
COMPRESSIONS = ("none", "zstd", "lz4")


def _time(t_ns: int):
    return T["builtin_interfaces/msg/Time"](sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def _message(msgtype: str, value: float, t_ns: int, frame: str):
    if msgtype == topics.WRENCH:
        vec = T["geometry_msgs/msg/Vector3"]
        return T[msgtype](header=T["std_msgs/msg/Header"](stamp=_time(t_ns), frame_id=frame),
                          wrench=T["geometry_msgs/msg/Wrench"](force=vec(x=0.0, y=0.0, z=value),
                                                               torque=vec(x=0.0, y=0.0, z=0.0)))
    if msgtype == topics.IMU:  # linear acceleration only: orientation and angular velocity "not provided"
        vec, marked = T["geometry_msgs/msg/Vector3"], np.zeros(9)
        marked[0] = -1.0
        return T[msgtype](header=T["std_msgs/msg/Header"](stamp=_time(t_ns), frame_id=frame),
                          orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                          orientation_covariance=marked, angular_velocity=vec(x=0.0, y=0.0, z=0.0),
                          angular_velocity_covariance=marked.copy(), linear_acceleration=vec(x=0.0, y=0.0, z=value),
                          linear_acceleration_covariance=np.zeros(9))
    if msgtype == topics.CLOCK:
        return T[msgtype](clock=_time(int(round(value * 1e9))))
    return T[msgtype](data=value)


def _imu_is_acceleration_only(msg) -> None:
    """An Imu of the contract: orientation (identity) and angular velocity marked "not provided", linear
    acceleration x, y zero, its covariance "unknown" (all 0)."""
    assert (msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w) == (0.0, 0.0, 0.0, 1.0)
    assert list(msg.orientation_covariance) == list(msg.angular_velocity_covariance) == [-1.0] + [0.0] * 8
    assert (msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z) == (0.0, 0.0, 0.0)
    assert msg.linear_acceleration.x == msg.linear_acceleration.y == 0.0
    assert list(msg.linear_acceleration_covariance) == [0.0] * 9


def _write(path, compression="zstd", series=SERIES, storage="mcap") -> pathlib.Path:
    with BagWriter(path, storage, compression, META) as w:
        w.write_series(series, H, FRAMES)
    return path


@pytest.fixture(scope="module")
def bags(tmp_path_factory) -> dict[str, pathlib.Path]:
    """One bag per compression, in small chunks (several per bag)."""
    root = tmp_path_factory.mktemp("fast")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(mcap_writer, "CHUNK_BYTES", 20_000)
        return {c: _write(root / c, c) for c in COMPRESSIONS}


def _expected() -> list[tuple[str, int, float, str]]:
    """(topic, log time, value, frame) of every message, in the order written."""
    out = []
    for k in range(N):
        t_ns = int(round(k * H * 1e9))
        out += [(topics.absolute(t), t_ns, t_ns * 1e-9 if t == "/clock" else float(v[k]), FRAMES.get(t, ""))
                for t, v in SERIES.items()]
    return out


@pytest.mark.parametrize("frame", ["", "d", "damper", "abcdefg", "abcdefgh", "plant_quarter_car", "Δ"])
def test_cdr_arrays_are_serialize_cdr_byte_for_byte(frame):
    values = np.array([0.0, -1.5, 1e300, np.pi, -0.0])
    stamps = np.array([0, 999_999_999, 1_000_000_000, 1_765_000_000_123_456_789, 42], np.int64)
    for msgtype in sorted(cdr_arrays.FIXED):
        rows = cdr_arrays.encode(msgtype, stamps * 1e-9 if msgtype == topics.CLOCK else values, stamps, frame)
        for k in range(len(values)):
            value = stamps[k] * 1e-9 if msgtype == topics.CLOCK else values[k]
            want = TYPESTORE.serialize_cdr(_message(msgtype, value, int(stamps[k]), frame), msgtype)
            assert rows[k].tobytes() == want, (msgtype, frame, k)
            if msgtype != topics.CLOCK:  # the recorder's encoder (rclpy's bytes) agrees too
                assert want == cdr.encode(TOPIC_OF[msgtype], float(values[k]), int(stamps[k]), frame)


@pytest.mark.parametrize("compression", COMPRESSIONS)
def test_rosbags_decodes_every_message(bags, compression):
    got = []
    with Reader(bags[compression]) as reader:
        assert reader.storage.metadata.custom == META and reader.message_count == N * len(SERIES)
        assert reader.duration == (N - 1) * 1_000_000 + 1
        for conn, t_ns, raw in reader.messages():
            msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
            assert raw == TYPESTORE.serialize_cdr(msg, conn.msgtype)
            if conn.msgtype == topics.WRENCH:
                assert msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec == t_ns
                got.append((conn.topic, t_ns, msg.wrench.force.z, msg.header.frame_id))
            elif conn.msgtype == topics.IMU:
                assert msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec == t_ns
                _imu_is_acceleration_only(msg)
                got.append((conn.topic, t_ns, msg.linear_acceleration.z, msg.header.frame_id))
            elif conn.msgtype == topics.CLOCK:
                got.append((conn.topic, t_ns, msg.clock.sec + msg.clock.nanosec * 1e-9, ""))
            else:
                got.append((conn.topic, t_ns, msg.data, ""))
    assert got == _expected()
    with Reader(next(bags[compression].glob("*.mcap"))) as reader:  # the MCAP file alone, without metadata.yaml
        assert reader.message_count == N * len(SERIES) and len(list(reader.messages())) == N * len(SERIES)


@pytest.mark.parametrize("compression", COMPRESSIONS)
def test_mcap_readers_decode_every_message(bags, compression):
    path = next(bags[compression].glob("*.mcap"))
    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        got = []
        for schema, channel, message, msg in reader.iter_decoded_messages():
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            if schema.name == topics.WRENCH:
                assert msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec == message.log_time
                got.append((channel.topic, message.log_time, msg.wrench.force.z, msg.header.frame_id))
            elif schema.name == topics.IMU:
                assert msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec == message.log_time
                _imu_is_acceleration_only(msg)
                got.append((channel.topic, message.log_time, msg.linear_acceleration.z, msg.header.frame_id))
            elif schema.name == topics.CLOCK:
                assert msg.clock.sec * 1_000_000_000 + msg.clock.nanosec == message.log_time
                got.append((channel.topic, message.log_time, msg.clock.sec + msg.clock.nanosec * 1e-9, ""))
            else:
                got.append((channel.topic, message.log_time, msg.data, ""))
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        summary = reader.get_summary()
    want = _expected()
    assert got == want
    assert metadata["mrs"] == META
    assert rosbag2_metadata.read(bags[compression]) == yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])
    assert summary.statistics.message_count == len(want) and len(summary.chunk_indexes) > 3
    assert {c.compression for c in summary.chunk_indexes} == {"" if compression == "none" else compression}
    with path.open("rb") as f:  # the streaming reader checks the summary's CRC
        streamed = list(NonSeekingReader(f, validate_crcs=True).iter_messages(log_time_order=False))
    assert len(streamed) == len(want)


def test_read_bag_is_the_same_for_every_compression_and_equals_the_generic_reader(bags):
    results = {c: read_bag(b, with_types=True) for c, b in bags.items()}
    data, types = results["none"]
    for c in COMPRESSIONS:
        info = rosbag2_metadata.read(bags[c])
        assert mcap_reader.read_fixed(bags[c], info) is not None  # the fast path read it
        generic = read_bag_generic(bags[c])
        for got in (results[c], generic):
            assert got[1] == types and list(got[0]) == list(data)
            for topic, (t, v) in data.items():
                np.testing.assert_array_equal(got[0][topic][0], t)
                np.testing.assert_array_equal(got[0][topic][1], v)
    assert types == {t.lstrip("/"): topics.msg_type(t) for t in SERIES}
    t = np.rint(np.arange(N) * H * 1e9) * 1e-9
    for topic, values in SERIES.items():
        np.testing.assert_array_equal(data[topic.lstrip("/")][0], t)
        np.testing.assert_array_equal(data[topic.lstrip("/")][1], t if topic == "/clock" else values)


def test_read_signals_gives_every_data_type(bags):
    """mr_analysis.signals (message by message, rosbags) reads the value of every data type: Float64 data,
    WrenchStamped force.z, Imu linear_acceleration.z."""
    data = [t for t in SERIES if t != "/clock"]
    assert {topics.msg_type(t) for t in data} == set(TOPIC_OF)
    got = read_signals(bags["zstd"], data)
    for topic in data:
        np.testing.assert_array_equal(got[topic].values, SERIES[topic])
        np.testing.assert_array_equal(got[topic].t, np.rint(np.arange(N) * H * 1e9) * 1e-9)


def _record(path: pathlib.Path, kill_copy: pathlib.Path) -> tuple[dict[str, list], dict[str, int]]:
    """Write as the recorder does: topics arriving out of step and out of time order, diagnostics between, a
    flush now and then; copy the bag as a SIGKILL after the third flush would leave it.  Returns the (log time,
    value) written per topic and how many of them were flushed at the copy."""
    written: dict[str, list] = {}
    flushed: dict[str, int] = {}
    diag = TYPESTORE.serialize_cdr(T[topics.DIAGNOSTICS](header=T["std_msgs/msg/Header"](stamp=_time(0), frame_id=""),
                                                         status=[]), topics.DIAGNOSTICS)
    order = RNG.permutation([t for t in SERIES if t != "/clock"])
    with BagWriter(path, compression="zstd", metadata=META) as w:
        for name in [*SERIES, topics.DIAGNOSTICS_TOPIC]:
            w.connection(name)
        for k in range(300):
            for topic in order[: 1 + k % len(order)]:
                t_ns = 10_000_000 + k * 1_000_000 + int(RNG.integers(-3_000_000, 3_000_000))  # arrival times
                value = float(SERIES[topic][k])
                w.write_raw(topic, t_ns, cdr.encode(topic, value, t_ns, FRAMES.get(topic, "")))
                written.setdefault(topic, []).append((t_ns, value))
            if k % 50 == 0:
                w.write_raw(topics.DIAGNOSTICS_TOPIC, k * 1_000_000, diag)
            if k % 97 == 96:
                w.flush()
                if k > 200:
                    shutil.copytree(path, kill_copy)
                    flushed = {t: len(rows) for t, rows in written.items()}
    return written, flushed


def _by_time(rows: list) -> tuple[np.ndarray, np.ndarray]:
    """(t [s], values) of (log time, value) rows by log time, ties in the order written."""
    rows = sorted(rows, key=lambda r: r[0])
    return np.array([r[0] for r in rows]) * 1e-9, np.array([r[1] for r in rows])


def test_the_recorders_path_reads_fast_and_repairs(tmp_path, monkeypatch):
    monkeypatch.setattr(mcap_writer, "CHUNK_BYTES", 8_000)
    bag, killed = tmp_path / "rec", tmp_path / "killed"
    written, flushed = _record(bag, killed)
    info = rosbag2_metadata.read(bag)
    fast = mcap_reader.read_fixed(bag, info)
    generic, types = read_bag_generic(bag)
    assert fast is not None and set(fast) == set(generic) == set(written)
    assert types["diagnostics"] == topics.DIAGNOSTICS
    for topic, rows in written.items():
        t, values = _by_time(rows)
        for got in (fast, generic):
            np.testing.assert_array_equal(got[topic][0], t)
            np.testing.assert_array_equal(got[topic][1], values)
    assert bag_provenance(bag) == META
    # killed after its third flush: no summary, no metadata.yaml; bag_repair rebuilds the flushed part
    assert not (killed / "metadata.yaml").exists()
    report = bag_repair.repair(killed)
    repaired = read_bag(report.repaired)
    assert bag_provenance(report.repaired) == META
    assert report.messages == sum(flushed.values()) + 6  # and the diagnostics of k = 0, 50, ..., 250
    assert set(repaired) == set(flushed)
    for topic, n in flushed.items():
        t, values = _by_time(written[topic][:n])
        np.testing.assert_array_equal(repaired[topic][0], t)
        np.testing.assert_array_equal(repaired[topic][1], values)


def test_foreign_bags_fall_back_and_still_read(tmp_path):
    """A rosbags-written bag whose frame_id changes length (as a real rig's might) and a sqlite3 bag."""
    foreign = tmp_path / "foreign"
    force, accel = SERIES["damper/force"], SERIES["sensors/body_imu"]
    with Writer(foreign, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {topics.WRENCH: w.add_connection("/damper/force", topics.WRENCH, typestore=TYPESTORE),
                 topics.IMU: w.add_connection("/sensors/body_imu", topics.IMU, typestore=TYPESTORE)}
        for k, (f, a) in enumerate(zip(force, accel)):
            for msgtype, value in ((topics.WRENCH, f), (topics.IMU, a)):
                w.write(conns[msgtype], k * 1_000_000, TYPESTORE.serialize_cdr(
                    _message(msgtype, float(value), k * 1_000_000, f"node{k}"), msgtype))
    assert mcap_reader.read_fixed(foreign, rosbag2_metadata.read(foreign)) is None
    data = read_bag(foreign)
    np.testing.assert_array_equal(data["damper/force"][1], force)
    np.testing.assert_array_equal(data["sensors/body_imu"][1], accel)
    np.testing.assert_array_equal(data["sensors/body_imu"][0], np.arange(N) * 1_000_000 * 1e-9)
    assert bag_provenance(foreign) == {}

    sqlite = _write(tmp_path / "sqlite", None, storage="sqlite3")
    assert rosbag2_metadata.read(sqlite)["storage_identifier"] == "sqlite3"
    data, types = read_bag(sqlite, with_types=True)
    ours, our_types = read_bag(_write(tmp_path / "mcap"), with_types=True)
    assert types == our_types and bag_provenance(sqlite) == META
    for topic, (t, v) in ours.items():
        np.testing.assert_array_equal(data[topic][0], t)
        np.testing.assert_array_equal(data[topic][1], v)


def test_a_bag_without_provenance_has_an_empty_one(tmp_path):
    with BagWriter(tmp_path / "plain") as w:
        w.write_series({"damper/force": np.ones(3)}, H, {})
    assert bag_provenance(tmp_path / "plain") == {}
    assert "custom_data: {}" in (tmp_path / "plain" / "metadata.yaml").read_text()


def test_an_empty_series_still_makes_a_complete_bag(tmp_path):
    with BagWriter(tmp_path / "empty") as w:
        w.write_series({"damper/force": np.zeros(0), "/clock": np.zeros(0)}, H, {})
    assert read_bag(tmp_path / "empty", with_types=True) == ({}, {"damper/force": topics.WRENCH, "clock": topics.CLOCK})
    with next((tmp_path / "empty").glob("*.mcap")).open("rb") as f:
        records = list(NonSeekingReader(f, validate_crcs=True).iter_decoded_messages())
        f.seek(0)
        summary = make_reader(f).get_summary()
    assert records == [] and len(summary.channels) == 2 and len(summary.chunk_indexes) == 1


@pytest.mark.parametrize("storage, compression, words", [
    ("sqlite3", "zstd", ["sqlite3", "'zstd'", "mcap with 'none', 'zstd', 'lz4'", "sqlite3 with 'none'"]),
    ("sqlite3", "lz4", ["sqlite3", "'lz4'", "sqlite3 with 'none'"]),
    ("mcap", "gzip", ["'gzip'", "mcap with 'none', 'zstd', 'lz4'"]),
    ("rosbag", None, ["'rosbag'", "mcap, sqlite3"]),
])
def test_bad_storage_or_compression_is_refused_by_name(tmp_path, storage, compression, words):
    with pytest.raises(ValueError) as err:
        BagWriter(tmp_path / "bad", storage, compression)
    assert all(w in str(err.value) for w in words), str(err.value)
    assert not (tmp_path / "bad").exists()
    with pytest.raises(TypeError):
        BagWriter(tmp_path / "bad", metadata={"seeds": [1, 2]})
