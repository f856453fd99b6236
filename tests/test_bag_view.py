"""``mrs view BAG``: a recorded bag played to Foxglove over the Foxglove WebSocket protocol (mr_bringup.bag_view).

No ROS graph: a small bag (2 s of plant/body_acceleration and damper/force at 1 kHz, a few /diagnostics) is
written with BagWriter and played on port 0.  A websockets client checks what Foxglove would see: the server's
time and playback capabilities and the bag's time range, the topics with their ROS 2 schemas, the decimated
messages byte for byte at their log times, paced at the chosen speed.  The playback controls (play, pause,
seek, speed) are checked on the clock with a fake wall clock, through the listener with duck-typed requests and
through the playback loop on a fake server; then the bad inputs and the command line.
"""

from __future__ import annotations

import json
import math
import struct
import threading
import time
from types import SimpleNamespace

import pytest
from foxglove.websocket import PlaybackCommand, PlaybackStatus
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from mr_analysis.bags import TYPESTORE, BagWriter
from mr_bringup import bag_view, cli, live_view
from mr_bringup.bag_view import BagPlayer, Decimator, PlaybackClock
from mr_runtime import cdr
from mrs_testing.foxglove_client import SUBPROTOCOLS, FoxgloveClient, float64, free_tcp_port

pytestmark = pytest.mark.timeout(60)

MS = 1_000_000  # ns
S = 1_000_000_000  # ns
N = 2000  # samples of each 1 kHz topic: 2 s
#: /diagnostics log times [ns]; two of them 10 ms apart (the whole topics are never decimated)
DIAG_NS = (0, 500 * MS, 510 * MS, 1500 * MS)
BODY, FORCE, DIAG = "/plant/body_acceleration", "/damper/force", "/diagnostics"


def body_value(k: int) -> float:
    """Body acceleration of sample k [m/s^2]: distinct for every k."""
    return 3.0 * math.sin(2 * math.pi * 1.7 * k * 1e-3) + k * 1e-6


def diagnostics_cdr(i: int) -> bytes:
    msgs = TYPESTORE.types
    status = msgs["diagnostic_msgs/msg/DiagnosticStatus"](level=0, name="damper", message=f"ok {i}",
                                                          hardware_id="", values=[])
    header = msgs["std_msgs/msg/Header"](stamp=msgs["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="")
    msg = msgs["diagnostic_msgs/msg/DiagnosticArray"](header=header, status=[status])
    return bytes(TYPESTORE.serialize_cdr(msg, "diagnostic_msgs/msg/DiagnosticArray"))


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """The test bag (MCAP), messages written in log-time order as a recorder writes them."""
    path = tmp_path_factory.mktemp("view") / "bag"
    diags = dict(zip(DIAG_NS, range(len(DIAG_NS))))
    with BagWriter(path) as writer:
        for k in range(N):
            t = k * MS
            if t in diags:
                writer.write_raw("diagnostics", t, diagnostics_cdr(diags[t]))
            writer.write_raw("plant/body_acceleration", t, cdr.float64(body_value(k)))
            writer.write_raw("damper/force", t, cdr.wrench_stamped(-0.5 * k, t, "damper"))
    return path


@pytest.fixture(scope="module")
def custom_bag(tmp_path_factory):
    """A sqlite3 bag with a topic of a type the Jazzy type store does not know, and a Float64 topic."""
    path = tmp_path_factory.mktemp("view") / "custom"
    store = get_typestore(Stores.ROS2_JAZZY)  # a store of its own: the shared TYPESTORE stays as it is
    store.register(get_types_from_msg("float64 x\n", "my_msgs/msg/Custom"))
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3)
    writer.open()
    custom = writer.add_connection("/custom", "my_msgs/msg/Custom", typestore=store)
    known = writer.add_connection("/x", "std_msgs/msg/Float64", typestore=store)
    for k in range(100):
        raw = store.serialize_cdr(store.types["my_msgs/msg/Custom"](x=float(k)), "my_msgs/msg/Custom")
        writer.write(custom, k * 10 * MS, bytes(raw))
        writer.write(known, k * 10 * MS, cdr.float64(float(k)))
    writer.close()
    return path


# --------------------------------------------------------------------------------------------- helpers
class FakeChannel:
    def __init__(self, topic: str, logged: list) -> None:
        self.topic, self.logged = topic, logged

    def log(self, raw: bytes, log_time: int) -> None:
        self.logged.append((self.topic, log_time, raw))


class FakeServer:
    """What BagPlayer.run needs of a LiveServer, recording what it is given; schemas resolved as the real one
    does (so an unknown type raises as there)."""

    url, port = "fake://", 0

    def __init__(self) -> None:
        self.logged: list = []
        self.times: list[int] = []
        self.states: list = []

    def channel(self, topic: str, msgtype: str) -> FakeChannel:
        live_view.ros2_schema(msgtype)
        return FakeChannel(topic, self.logged)

    def broadcast_time(self, t_ns: int) -> None:
        self.times.append(t_ns)

    def broadcast_playback_state(self, state) -> None:
        self.states.append(state)


class FakeWall:
    """A wall clock [ns] that moves only when told."""

    def __init__(self) -> None:
        self.t = 10 * S

    def __call__(self) -> int:
        return self.t

    def advance(self, seconds: float) -> None:
        self.t += round(seconds * S)


def until(predicate, timeout_s: float = 10.0) -> None:
    """Wait (polling, test side only) until ``predicate()`` holds; fail after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout_s} s waiting for {predicate}")
        time.sleep(0.005)


def request(command, speed: float = 1.0, seek_ns: int | None = None, request_id: str = "r"):
    """A duck-typed foxglove PlaybackControlRequest."""
    return SimpleNamespace(playback_command=command, playback_speed=speed, seek_time=seek_ns, request_id=request_id)


class PlayerThread:
    """``player.run(server)`` in a thread; ``join`` stops it if it outlives its timeout."""

    def __init__(self, player: BagPlayer, server) -> None:
        self.player, self.result, self.error = player, None, None
        self.thread = threading.Thread(target=self._run, args=(server,), daemon=True)
        self.thread.start()

    def _run(self, server) -> None:
        try:
            self.result = self.player.run(server)
        except BaseException as exc:  # reported by join
            self.error = exc

    def join(self, timeout_s: float = 20.0) -> dict:
        self.thread.join(timeout_s)
        if self.thread.is_alive():
            self.player.stop()
            self.thread.join(5.0)
            pytest.fail(f"the player did not finish within {timeout_s} s")
        if self.error is not None:
            raise self.error
        return self.result


# --------------------------------------------------------------------------------------------- over the network
def watch(url: str, player: BagPlayer, server) -> dict:
    """Connect as Foxglove does, subscribe to the body acceleration, then start playback (so nothing is sent
    before the subscription) and take every frame until the player is done."""
    client = FoxgloveClient(url, timeout=10.0)
    try:
        client.read_until(lambda c: c.server_info and len(c.channels) >= 3, timeout=10.0)
        client.subscribe(BODY)
        deadline = time.monotonic() + 10
        while not player.listener.subscribed.is_set():
            assert time.monotonic() < deadline, "the server never saw the subscription"
            time.sleep(0.005)
        runner = PlayerThread(player, server)
        data = client.collect(45.0, first_timeout=10.0, until=lambda: not runner.thread.is_alive())[BODY]
    finally:
        client.close()
    return {"subprotocol": client.subprotocol, "info": client.server_info, "channels": client.channels,
            "runner": runner, "data": data, "times": client.times}


def test_bag_served_to_a_foxglove_client(bag):
    """Schemas, decimated messages at their log times with the bag's bytes, time broadcasts, pacing."""
    speed, rate = 4.0, 50.0
    with BagPlayer(bag, speed=speed, rate_hz=rate) as player:
        server = player.serve("127.0.0.1", 0)
        port, url = server.port, server.url
        try:
            player.open_channels(server)  # advertised to the client on connect
            got = watch(server.url, player, server)
            result = got["runner"].join()
        finally:
            player.stop()
            server.close()

    assert got["subprotocol"] in SUBPROTOCOLS
    info = got["info"]
    assert info["op"] == "serverInfo"
    assert {"time", "playbackControl"} <= set(info["capabilities"]), info["capabilities"]
    assert "cdr" in info["supportedEncodings"]
    assert info["dataStartTime"] == {"sec": 0, "nsec": 0}
    assert info["dataEndTime"] == {"sec": 1, "nsec": (N - 1) * MS - S}
    channels = got["channels"]
    assert set(channels) == {BODY, FORCE, DIAG}
    for topic, schema in ((BODY, "std_msgs/msg/Float64"), (FORCE, "geometry_msgs/msg/WrenchStamped"),
                          (DIAG, "diagnostic_msgs/msg/DiagnosticArray")):
        assert channels[topic]["schemaName"] == schema
        assert channels[topic]["encoding"] == "cdr"
        assert channels[topic]["schemaEncoding"] == "ros2msg"
    assert "float64 data" in channels[BODY]["schema"]

    # decimated to `rate` per wall second: one message every speed / rate = 80 ms of bag time
    data = got["data"]
    gap_ns = round(speed / rate * S)
    times = [d[0] for d in data]
    assert times == list(range(0, N * MS, gap_ns)), times
    for t_ns, payload, _ in data:
        assert float64(payload) == body_value(t_ns // MS)

    # paced at `speed`: the messages span (t_last - t_first) / speed of wall time at least (loosely)
    span_wall = data[-1][2] - data[0][2]
    assert span_wall >= 0.8 * (times[-1] - times[0]) / S / speed, span_wall
    assert result["wall_s"] >= 0.8 * result["duration_s"] / speed
    assert result["wall_s"] < 30.0

    # the bag time, broadcast along (ending at the last message)
    assert got["times"], "no time broadcast"
    assert got["times"] == sorted(got["times"])
    assert 0 <= got["times"][0] and got["times"][-1] == (N - 1) * MS

    n_decimated = len(range(0, N * MS, gap_ns))
    assert result["messages_sent"] == 2 * n_decimated + len(DIAG_NS)  # body, force; every diagnostics message
    assert result["messages_in_bag"] == 2 * N + len(DIAG_NS)
    assert result["topics"] == sorted([BODY, FORCE, DIAG])
    assert result["duration_s"] == pytest.approx((N - 1) * 1e-3)
    assert port > 0 and result["port"] == port and result["url"] == url == f"ws://127.0.0.1:{port}"
    assert (result["speed"], result["rate_hz"], result["loops"], result["interrupted"]) == (speed, rate, 0, False)


# --------------------------------------------------------------------------------------------- controls
def test_clock_pause_seek_and_speed():
    wall = FakeWall()
    clock = PlaybackClock(0, 10 * S, speed=2.0, now_ns=wall)
    wall.advance(1.0)
    assert clock.now_ns() == 2 * S
    clock.pause()
    wall.advance(5.0)
    assert clock.now_ns() == 2 * S  # pause stops the clock
    assert clock.wall_until(3 * S) == math.inf and clock.wall_until(S) == 0.0
    clock.play()
    wall.advance(0.5)
    assert clock.now_ns() == 3 * S

    assert clock.seek(7 * S) == 7 * S and clock.now_ns() == 7 * S and clock.generation == 1  # seek jumps
    assert clock.seek(-S) == 0 and clock.seek(99 * S) == 10 * S  # clamped to the bag
    assert clock.generation == 3
    clock.seek(5 * S)

    clock.set_speed(4.0)  # speed changes the pacing, from where the clock is
    assert clock.wall_until(7 * S) == pytest.approx(0.5)
    wall.advance(0.25)
    assert clock.now_ns() == 6 * S
    wall.advance(100.0)
    assert clock.now_ns() == 10 * S  # never past the end
    for bad in (0.0, -1.0, 1000.5, math.nan):
        with pytest.raises(ValueError, match="allowed: more than 0 and at most 1000"):
            clock.set_speed(bad)
    assert clock.speed == 4.0


def test_clock_wait_returns_on_seek_and_stop():
    clock = PlaybackClock(0, 10 * S, speed=1.0, playing=False)
    _, generation = clock.seek_point()
    threading.Timer(0.05, clock.seek, args=(S,)).start()
    t0 = time.monotonic()
    assert not clock.wait_until(5 * S, generation, 10.0)  # woken by the seek, not the 10 s
    assert time.monotonic() - t0 < 5.0
    assert not clock.wait_until(0, generation, 10.0)  # a seek since: at once
    sought, generation = clock.seek_point()
    assert sought == S
    assert clock.wait_until(S, generation, 10.0)  # where the clock is: due
    threading.Timer(0.05, clock.stop).start()
    assert not clock.wait_until(5 * S, generation, 10.0) and clock.stopped


def test_decimator():
    dec = Decimator(50.0)
    assert dec.gap_ns(4.0) == 80 * MS and dec.gap_ns(1.0) == 20 * MS
    assert dec.due(BODY, 0, 4.0)
    dec.sent(BODY, 0)
    assert not dec.due(BODY, 79 * MS, 4.0) and dec.due(BODY, 80 * MS, 4.0)
    assert dec.due(FORCE, 1 * MS, 4.0)  # per topic
    dec.sent(DIAG, 0)
    assert dec.due(DIAG, 1 * MS, 4.0) and dec.due("/mrs/events", 0, 4.0)  # never decimated
    dec.reset()
    assert dec.due(BODY, 1 * MS, 4.0)


def test_listener_answers_playback_requests(bag):
    lines = []
    with BagPlayer(bag, speed=4.0, playing=False, log=lines.append) as player:
        listener = player.listener
        state = listener.on_playback_control_request(request(PlaybackCommand.Play, 2.0, request_id="a"))
        assert (state.status, state.playback_speed, state.did_seek, state.request_id) == (
            PlaybackStatus.Playing, 2.0, False, "a")
        assert player.clock.playing and player.clock.speed == 2.0

        state = listener.on_playback_control_request(request(PlaybackCommand.Pause, 2.0, S, "b"))
        assert (state.status, state.current_time, state.did_seek, state.request_id) == (
            PlaybackStatus.Paused, S, True, "b")
        assert player.clock.now_ns() == S

        state = listener.on_playback_control_request(request(PlaybackCommand.Pause, 5000.0, 99 * S))
        assert state.playback_speed == 1000.0 and state.current_time == (N - 1) * MS  # clamped
        assert "at most 1000" in lines[-1]
        state = listener.on_playback_control_request(request(PlaybackCommand.Pause, 0.0))
        assert state.playback_speed == 1000.0 and "kept 1000" in lines[-1]


def test_playback_loop_follows_pause_seek_and_play(bag):
    """Through the real loop on a fake server: paused at the start, a seek while paused, then play to the end."""
    server = FakeServer()
    with BagPlayer(bag, speed=50.0, rate_hz=1000.0, playing=False) as player:
        runner = PlayerThread(player, server)
        until(lambda: len(server.logged) == 3)  # paused: the messages at t = 0 only
        time.sleep(0.1)
        assert [(topic, t) for topic, t, _ in server.logged] == [(DIAG, 0), (BODY, 0), (FORCE, 0)]
        assert player.clock.now_ns() == 0

        player.seek(1500 * MS)
        until(lambda: len(server.logged) == 6)  # the messages at the seek time, still paused
        time.sleep(0.1)
        assert {(topic, t) for topic, t, _ in server.logged[3:]} == {(DIAG, 1500 * MS), (BODY, 1500 * MS),
                                                                    (FORCE, 1500 * MS)}
        assert player.clock.now_ns() == 1500 * MS and len(server.logged) == 6

        player.play()
        result = runner.join()
    body = [t for topic, t, _ in server.logged if topic == BODY]
    gap = round(50.0 / 1000.0 * S)  # 50 ms
    assert body == [0, *range(1500 * MS, N * MS, gap)]
    assert result["messages_sent"] == len(server.logged) and player.ended
    assert server.times[-1] == (N - 1) * MS
    assert server.states[-1].status == PlaybackStatus.Ended


def test_loop_starts_again_until_stopped(bag):
    server = FakeServer()
    with BagPlayer(bag, speed=1000.0, rate_hz=1000.0, loop=True) as player:  # 2 ms a pass
        runner = PlayerThread(player, server)
        until(lambda: player.loops >= 3)
        player.stop()
        result = runner.join()
    assert result["loops"] >= 3 and not player.ended
    assert any(state.did_seek and state.current_time < 100 * MS for state in server.states)  # back to the start


def test_unknown_type_skipped_and_sqlite3_played(custom_bag):
    lines = []
    server = FakeServer()
    with BagPlayer(custom_bag, speed=10.0, rate_hz=1000.0, log=lines.append) as player:  # 10 ms: none decimated
        result = player.run(server)
    assert result["topics"] == ["/x"]
    assert result["skipped_topics"] == {"/custom": "my_msgs/msg/Custom"}
    assert any("/custom" in line and "my_msgs/msg/Custom" in line for line in lines)
    assert {topic for topic, _, _ in server.logged} == {"/x"}
    assert result["messages_sent"] == 100 and result["messages_in_bag"] == 200
    assert [struct.unpack("<d", raw[4:])[0] for _, _, raw in server.logged] == [float(k) for k in range(100)]


# --------------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("speed", [0, -1.0, 1000.001, math.nan, math.inf, "fast"])
def test_bad_speed_refused(bag, speed):
    with pytest.raises(ValueError, match=r"playback speed .* is invalid; allowed: more than 0 and at most 1000"):
        bag_view.view_bag(bag, speed=speed, port=0)
    with pytest.raises(ValueError, match="allowed: more than 0"):
        BagPlayer(bag, speed=speed)


def test_speed_limits_accepted():
    assert bag_view.check_speed(1000) == 1000.0 and bag_view.check_speed(1e-3) == 1e-3


def test_bad_bag_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist; give a rosbag2 bag directory"):
        bag_view.view_bag(tmp_path / "missing", port=0)
    with pytest.raises(FileNotFoundError, match="is not a rosbag2 bag \\(no metadata.yaml\\)"):
        BagPlayer(tmp_path)
    (tmp_path / "notes.txt").write_text("not a bag")
    with pytest.raises(ValueError, match="cannot be read"):
        BagPlayer(tmp_path / "notes.txt")


def test_bad_rate_and_endpoint_refused(bag):
    with pytest.raises(ValueError, match="allowed: 0.1 to 1000"):
        bag_view.view_bag(bag, rate_hz=0.0, port=0)
    with pytest.raises(ValueError, match="port 70000 is invalid"):
        bag_view.view_bag(bag, port=70000)


# --------------------------------------------------------------------------------------------- command line
def test_cli_options(bag):
    args = cli.build_parser().parse_args(["view", str(bag), "--speed", "2"])
    assert args.func is cli.cmd_view
    assert (args.bag, args.speed, args.port, args.host, args.rate, args.loop, args.no_wait, args.json) == (
        str(bag), 2.0, live_view.DEFAULT_PORT, live_view.DEFAULT_HOST, live_view.DEFAULT_RATE_HZ, False, False, False)
    args = cli.build_parser().parse_args(["view", str(bag), "--port", "0", "--host", "::1", "--rate", "10",
                                          "--loop", "--json"])
    assert (args.port, args.host, args.rate, args.loop, args.json) == (0, "::1", 10.0, True, True)


@pytest.mark.timeout(60)
def test_view_waits_for_a_client_before_playing(bag):
    """``mrs view`` (without --no-wait) plays from the first subscription: a client that connects late still gets
    the bag from its start."""
    port, out = free_tcp_port(), {}
    thread = threading.Thread(target=lambda: out.update(bag_view.view_bag(bag, speed=20.0, port=port)), daemon=True)
    thread.start()
    time.sleep(1.0)  # the bag (0.3 s of wall time at 20x) would be over by now had it not waited
    client = FoxgloveClient(f"ws://127.0.0.1:{port}", timeout=20.0)
    try:
        client.read_until(lambda c: BODY in c.channels, timeout=10.0)
        client.subscribe(BODY)
        data = client.collect(30.0, first_timeout=10.0, until=lambda: not thread.is_alive())[BODY]
    finally:
        client.close()
    thread.join(10.0)
    assert data and data[0][0] == 0 and out["messages_sent"] > 0 and not out["interrupted"]


def test_cli_view_json_and_errors(bag, tmp_path, capsys):
    assert cli.main(["view", str(bag), "--speed", "200", "--port", "0", "--rate", "1000", "--no-wait", "--json"]) == 0
    out, err = capsys.readouterr()
    result = json.loads(out)
    assert result["bag"] == str(bag) and result["messages_in_bag"] == 2 * N + len(DIAG_NS)
    assert result["messages_sent"] == 2 * len(range(0, N * MS, 200 * MS)) + len(DIAG_NS)
    assert "view " in err and "messages sent" in err  # progress on stderr
    assert cli.main(["view", str(tmp_path / "missing")]) == 2
    assert "error: bag" in capsys.readouterr().err
    assert cli.main(["view", str(bag), "--speed", "0"]) == 2
    assert "allowed: more than 0 and at most 1000" in capsys.readouterr().err
