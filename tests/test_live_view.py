"""The live view (``mrs run ... --live``): a Foxglove WebSocket client written from the published protocol
connects to a running graph, gets the server info and every graph topic's channel with its ROS 2 schema,
subscribes, and receives the graph's own CDR messages, decimated, at the rate asked for."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from mr_analysis.bags import TYPESTORE
from mr_bringup import live_view
from mr_bringup.cli import main as mrs_main
from mr_bringup.scenario import load_scenario
from mr_core import topics
from mrs_testing.foxglove_client import SUBPROTOCOLS, FoxgloveClient, float64, free_tcp_port
from mrs_testing.graph_util import isolated_env, needs_install
from mrs_testing.sockets import listening

BODY_ACC = "/plant/body_acceleration"
DAMPER_FORCE = "/damper/force"


def start_live_run(domain, tmp_path, port, *args):
    return subprocess.Popen([sys.executable, "-m", "mr_bringup.cli", "run", "quarter_car_onoff", "--bag",
                             str(tmp_path / "bag"), "--no-plots", "--json", "--live", str(port), *args],
                            env=isolated_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(proc) -> dict:
    out, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, err[-3000:]
    return json.loads(out)


def bag_messages(bag, topic: str) -> dict[int, bytes]:
    """log time [ns] -> CDR of every message of ``topic`` in the bag."""
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return {t: bytes(raw) for _, t, raw in reader.messages(connections=conns)}


def watch_to_the_end(proc, port: int, wanted: set[str], *subscribe: str, pause_s: float = 0.0):
    """Connect to the run's live view, wait for the ``wanted`` channels (then ``pause_s``, the run still going),
    subscribe, and collect until the run ends (the server closes): the (closed) client and its messages."""
    client = None
    try:
        client = FoxgloveClient(f"ws://127.0.0.1:{port}", alive=lambda: proc.poll() is None)
        client.read_until(lambda c: c.server_info and wanted <= set(c.channels))
        if pause_s:
            time.sleep(pause_s)
            assert proc.poll() is None
        client.subscribe(*subscribe)
        return client, client.collect(600.0, first_timeout=120.0)
    except Exception:
        proc.kill()
        raise
    finally:
        if client is not None:
            client.close()


def graph_channels(scenario) -> set[str]:
    return {topics.absolute(t) for t in scenario.topics()} | {topics.DIAGNOSTICS_TOPIC, topics.EVENTS_TOPIC}


@needs_install
@pytest.mark.graph
@pytest.mark.timeout(240)
def test_realtime_run_is_served_to_a_foxglove_client_decimated(domain, tmp_path):
    port = free_tcp_port()
    proc = start_live_run(domain, tmp_path, port, "--mode", "realtime", "--duration", "8")
    client = None
    try:
        client = FoxgloveClient(f"ws://127.0.0.1:{port}", alive=lambda: proc.poll() is None)
        assert client.subprotocol in SUBPROTOCOLS
        assert listening(port) == {"127.0.0.1"}  # localhost only by default: not 0.0.0.0, not [::]
        wanted = graph_channels(load_scenario("quarter_car_onoff"))
        client.read_until(lambda c: c.server_info and wanted <= set(c.channels))
        assert client.server_info["supportedEncodings"] == ["cdr"]
        for name in wanted:
            ch = client.channels[name]
            msgtype = topics.msg_type(name)
            assert (ch["encoding"], ch["schemaName"], ch["schemaEncoding"]) == ("cdr", msgtype, "ros2msg"), ch
            assert ch["schema"] == TYPESTORE.generate_msgdef(msgtype, ros_version=2)[0]
        client.subscribe(BODY_ACC, topics.DIAGNOSTICS_TOPIC)
        got = client.collect(3.0)
    finally:
        if client is not None:
            client.close()
    result = finish(proc)

    samples = got[BODY_ACC]
    log_ns = np.array([t for t, _, _ in samples])
    spacing_ms = np.diff(log_ns) * 1e-6
    print(f"{len(samples)} messages in 3 s; log-time spacing median {np.median(spacing_ms):.2f} ms, "
          f"min {spacing_ms.min():.2f}, max {spacing_ms.max():.2f}")
    # decimated to 50 Hz: one sample in about 20 of the 1 kHz steps, never faster (a late tick only stretches it)
    assert 15.0 <= np.median(spacing_ms) <= 30.0
    assert 0.4 * 150 <= len(samples) <= 1.1 * 150 + 3
    # each message is the graph's own sample: the bag holds the same CDR at the same (wall-clock) stamp
    recorded = bag_messages(tmp_path / "bag", BODY_ACC)
    assert all(recorded.get(t) == payload for t, payload, _ in samples)
    values = [float64(payload) for _, payload, _ in samples]
    assert np.all(np.isfinite(values)) and np.std(values) > 0.0
    names = {s.name for _, p, _ in got[topics.DIAGNOSTICS_TOPIC]
             for s in TYPESTORE.deserialize_cdr(p, topics.msg_type(topics.DIAGNOSTICS_TOPIC)).status}
    assert {"/plant", "/damper"} <= names
    assert result["schedule"]["steps_due"] == 8000  # the run lasted its duration (a late tick may skip a step)


@needs_install
@pytest.mark.graph
@pytest.mark.timeout(240)
def test_lockstep_run_in_sim_time_with_a_node_over_dds(domain, tmp_path):
    """The plant in its own process: its topics reach the container's live view over DDS, the damper's in-process;
    both are logged at sim time k h, and the server advertises the graph's sim time."""
    port = free_tcp_port()
    proc = start_live_run(domain, tmp_path, port, "--duration", "3", "--own-process", "plant", "--live-rate", "25")
    client, got = watch_to_the_end(proc, port, {BODY_ACC, DAMPER_FORCE, topics.CLOCK_TOPIC}, BODY_ACC, DAMPER_FORCE)
    finish(proc)
    assert "time" in client.server_info["capabilities"]
    for name in (BODY_ACC, DAMPER_FORCE):
        samples = got[name]
        assert samples, name
        recorded = bag_messages(tmp_path / "bag", name)
        assert all(t % 1_000_000 == 0 for t, _, _ in samples)  # k h, h = 1 ms
        assert all(recorded[t] == payload for t, payload, _ in samples), name
        arrival = np.array([a for _, _, a in samples])
        if len(arrival) > 10:  # at most 25 a second, however fast the lockstep graph runs
            assert (len(arrival) - 1) / (arrival[-1] - arrival[0]) <= 25 * 1.5, name
    assert client.times and client.times == sorted(client.times)


@needs_install
@pytest.mark.graph
@pytest.mark.timeout(240)
def test_live_wait_starts_the_graph_once_a_viewer_subscribed(domain, tmp_path):
    """``--live-wait``: a viewer that connects seconds after the start still sees the run from its first steps."""
    port = free_tcp_port()
    proc = start_live_run(domain, tmp_path, port, "--duration", "3", "--live-wait")
    # 5 s before subscribing: without the wait, the 3 s lockstep run would be about over by then
    _, got = watch_to_the_end(proc, port, {BODY_ACC}, BODY_ACC, pause_s=5.0)
    finish(proc)
    got = got[BODY_ACC]
    assert got and got[0][0] < 0.5e9, got[:3]  # sim time of the first sample seen [ns]


def test_live_wait_needs_every_node_composed(capsys, tmp_path):
    assert mrs_main(["run", "quarter_car_onoff", "--live", "0", "--live-wait", "--own-process", "plant", "--bag",
                     str(tmp_path / "bag")]) == 2
    assert "--live-wait needs every node in the graph container" in capsys.readouterr().err


def test_server_listens_on_localhost_unless_told_otherwise():
    server = live_view.LiveServer("t", port=0)
    try:
        assert listening(server.port) == {"127.0.0.1"} and server.url == f"ws://127.0.0.1:{server.port}"
    finally:
        server.close()
    server = live_view.LiveServer("t", host="0.0.0.0", port=0)
    try:
        assert listening(server.port) == {"0.0.0.0"}
    finally:
        server.close()


@pytest.mark.parametrize("args, message", [
    (["--live", "0", "--live-rate", "0"], "rate 0.0 Hz is invalid; allowed: 0.1 to 1000"),
    (["--live", "0", "--live-host", "10.254.254.254"], "cannot be bound"),
    (["--live", "70000"], "port 70000 is invalid"),
])
def test_bad_live_options_are_refused_before_the_graph_starts(args, message, capsys, tmp_path):
    assert mrs_main(["run", "quarter_car_onoff", "--bag", str(tmp_path / "bag"), *args]) == 2
    assert message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # nothing started, nothing written


def test_a_busy_port_is_refused_before_the_graph_starts(capsys, tmp_path):
    busy = live_view.LiveServer("t", port=0)
    try:
        assert mrs_main(["run", "quarter_car_onoff", "--live", str(busy.port), "--bag", str(tmp_path / "bag")]) == 2
    finally:
        busy.close()
    assert "is in use; choose another with --live PORT" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("topic", sorted(topics.TOPICS))
def test_every_contract_topic_has_its_ros2_schema(topic):
    """Each graph topic (Float64, WrenchStamped, Imu, ...) is advertised with its full ROS 2 definition."""
    msgtype = topics.msg_type(topic)
    schema = live_view.ros2_schema(msgtype)
    assert (schema.name, schema.encoding) == (msgtype, "ros2msg")
    assert schema.data.decode() == TYPESTORE.generate_msgdef(msgtype, ros_version=2)[0]
    if msgtype == topics.IMU:
        assert "geometry_msgs/Vector3 linear_acceleration" in schema.data.decode()
