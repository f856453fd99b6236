"""The bag view: a recorded rosbag2 bag played to Foxglove over the Foxglove WebSocket protocol (``mrs view BAG``).

A :class:`BagPlayer` reads a bag (MCAP or sqlite3, as ``mrs run`` / ``mrs sim`` or ``ros2 bag record`` write it)
with ``rosbags`` and serves it on a :class:`mr_bringup.live_view.LiveServer`: one channel per topic (CDR, the
topic's ``ros2msg`` schema from the ROS 2 Jazzy type store; a topic of a type the store does not know is left
out, with a log line), every message byte for byte as recorded, logged at its bag log time.  So the repo's
Foxglove layout (``config/foxglove_layout.json``) shows a finished run as it shows a live one.

Pacing
    the messages go out at ``speed`` x real time, paced by the wall clock: a message logged at bag time t is
    sent when the playback clock (:class:`PlaybackClock`) reaches t, i.e. ``(t - t_first) / speed`` of wall time
    after the start.  The loop sleeps on a condition variable until then (never busy-waits) and is woken at once
    by a control.  The bag time is broadcast (Foxglove's ``time`` capability) at most 50 times a second.
Decimation
    per topic, in bag time: a message is sent if it is at least ``speed / rate_hz`` after the last one sent on
    its topic, so each topic reaches the viewer at most ``rate_hz`` times a wall second (the 1 kHz topics of a
    lockstep bag).  Slower topics pass through whole; ``/diagnostics`` and ``/mrs/events`` always do (an event
    burst is never thinned).
Controls
    the server advertises the bag's time range (Foxglove's playback controls); Foxglove's play, pause, speed and
    seek requests reach :meth:`BagPlayer.control` on the SDK's thread, which calls :meth:`BagPlayer.play`,
    :meth:`~BagPlayer.pause`, :meth:`~BagPlayer.set_speed` and :meth:`~BagPlayer.seek`; these only change the
    (locked) playback clock, and the playback loop, in the calling thread, follows it.

At the end the player starts again (``loop``) or returns after a short linger (so the last messages leave).
Ctrl-C stops it; :func:`view_bag` then closes the server and returns what was sent.
"""

from __future__ import annotations

import math
import pathlib
import threading
import time
from collections.abc import Callable

from foxglove.websocket import PlaybackCommand, PlaybackState, PlaybackStatus
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.typesys import TypesysError

from mr_bringup.live_view import (
    DEFAULT_HOST,
    DEFAULT_PORT,
    DEFAULT_RATE_HZ,
    LiveServer,
    SubscriptionListener,
    check_endpoint,
    check_rate,
)
from mr_core import topics

#: Playback speed [x real time]: more than the first, at most the second.
SPEED_RANGE = (0.0, 1000.0)
#: Shortest wall interval between two time broadcasts [s] (at most 50 a second).
TIME_PERIOD_S = 0.02
#: Wall interval between two playback-state broadcasts [s] (so a client that connects mid-way learns the state).
STATE_PERIOD_S = 1.0
#: Longest single wait of the playback loop [s]: it broadcasts the time and notices a stop between waits.
MAX_WAIT_S = TIME_PERIOD_S
#: Wall time the server stays up after the last message [s], so the SDK sends what it queued.
LINGER_S = 0.5
#: Topics sent whole, never decimated.
WHOLE_TOPICS = frozenset({topics.DIAGNOSTICS_TOPIC, topics.EVENTS_TOPIC})

Log = Callable[[str], None]


def _quiet(_message: str) -> None:
    """The default ``log``: say nothing."""


def check_speed(speed: float) -> float:
    """``speed`` [x real time] as a float, or ValueError naming the allowed range."""
    lo, hi = SPEED_RANGE
    try:
        ok = lo < float(speed) <= hi
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"playback speed {speed!r} is invalid; allowed: more than {lo:g} and at most {hi:g} "
                         "(x real time)")
    return float(speed)


def open_bag(path: str | pathlib.Path) -> Reader:
    """An open ``rosbags`` reader of the bag at ``path`` (a rosbag2 directory, or one .mcap / .db3 file).

    FileNotFoundError when nothing is there or the directory has no ``metadata.yaml``; ValueError when the bag
    cannot be read or holds no message.
    """
    path = pathlib.Path(path)
    what = "a rosbag2 bag directory (MCAP or sqlite3, with metadata.yaml) or one .mcap or .db3 file"
    if not path.exists():
        raise FileNotFoundError(f"bag '{path}' does not exist; give {what}")
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise FileNotFoundError(f"'{path}' is not a rosbag2 bag (no metadata.yaml); give {what}")
    try:
        reader = Reader(path)
        reader.open()
    except ReaderError as exc:
        raise ValueError(f"bag '{path}' cannot be read ({exc}); give {what}") from None
    if reader.message_count == 0:
        reader.close()
        raise ValueError(f"bag '{path}' holds no message; nothing to play")
    return reader


class PlaybackClock:
    """Bag time [ns] against wall time: where playback is, at what speed, playing or paused.  Thread-safe.

    Bag time runs from ``start_ns`` to ``end_ns`` (clamped there) at ``speed`` x the wall clock ``now_ns``
    (monotonic [ns]) while playing, and stands still while paused.  ``generation`` counts the seeks, so the
    playback loop knows when to read the bag again, from the time sought (:meth:`seek_point`).
    """

    def __init__(self, start_ns: int, end_ns: int, speed: float = 1.0, playing: bool = True,
                 now_ns: Callable[[], int] = time.monotonic_ns) -> None:
        self.start_ns, self.end_ns = int(start_ns), int(end_ns)
        self._now = now_ns
        self._cond = threading.Condition()
        self._speed = check_speed(speed)
        self._playing = bool(playing)
        self._bag_ns = self.start_ns  # bag time at the anchor
        self._wall_ns = now_ns()  # wall time of the anchor
        self._sought_ns = self.start_ns  # the time of the last seek
        self.generation = 0
        self.stopped = False

    # -- under the lock
    def _bag_now(self) -> int:
        if not self._playing:
            return self._bag_ns
        return min(self.end_ns, self._bag_ns + int((self._now() - self._wall_ns) * self._speed))

    def _reanchor(self) -> None:
        self._bag_ns, self._wall_ns = self._bag_now(), self._now()

    def _changed(self) -> None:
        self._cond.notify_all()

    # -- queries
    @property
    def speed(self) -> float:
        return self._speed

    @property
    def playing(self) -> bool:
        return self._playing

    def now_ns(self) -> int:
        """The bag time of now [ns]."""
        with self._cond:
            return self._bag_now()

    def seek_point(self) -> tuple[int, int]:
        """(the bag time of the last seek [ns], the start if none; seeks so far), taken together."""
        with self._cond:
            return self._sought_ns, self.generation

    def wall_until(self, t_ns: int) -> float:
        """Wall time [s] until bag time reaches ``t_ns`` (0 if it has; inf while paused)."""
        with self._cond:
            return self._wall_left(t_ns)

    def _wall_left(self, t_ns: int) -> float:
        left_ns = t_ns - self._bag_now()
        if left_ns <= 0:
            return 0.0
        return left_ns / self._speed * 1e-9 if self._playing else math.inf

    # -- controls
    def play(self) -> None:
        with self._cond:
            if not self._playing:
                self._wall_ns, self._playing = self._now(), True
                self._changed()

    def pause(self) -> None:
        with self._cond:
            if self._playing:
                self._reanchor()
                self._playing = False
                self._changed()

    def set_speed(self, speed: float) -> None:
        """Play on at ``speed`` [x real time] from where the clock is (ValueError outside :data:`SPEED_RANGE`)."""
        speed = check_speed(speed)
        with self._cond:
            self._reanchor()
            self._speed = speed
            self._changed()

    def seek(self, t_ns: int) -> int:
        """Jump to bag time ``t_ns`` (clamped to the bag's range); the time jumped to [ns]."""
        t_ns = min(max(int(t_ns), self.start_ns), self.end_ns)
        with self._cond:
            self._bag_ns, self._wall_ns, self._sought_ns = t_ns, self._now(), t_ns
            self.generation += 1
            self._changed()
        return t_ns

    def stop(self) -> None:
        with self._cond:
            self.stopped = True
            self._changed()

    def wait_until(self, t_ns: int, generation: int, max_s: float) -> bool:
        """Sleep until bag time reaches ``t_ns`` (True), for at most ``max_s`` [s] of wall time; False at once
        after a seek (``generation`` is no longer the clock's) or a stop, and when ``max_s`` ran out first."""
        with self._cond:
            if self.stopped or self.generation != generation:
                return False
            left = self._wall_left(t_ns)
            if left > 0.0:
                self._cond.wait(min(left, max_s))
                left = self._wall_left(t_ns)
            return left == 0.0 and not self.stopped and self.generation == generation


class Decimator:
    """Per topic: a message is due if it is at least ``speed / rate_hz`` [s] of bag time after the last one
    sent on its topic (``rate_hz`` messages per wall second); ``whole`` topics are always due."""

    def __init__(self, rate_hz: float, whole: frozenset[str] = WHOLE_TOPICS) -> None:
        self.rate_hz = check_rate(rate_hz)
        self.whole = whole
        self._last: dict[str, int] = {}

    def gap_ns(self, speed: float) -> int:
        """Least bag time between two messages of a topic [ns] at ``speed``."""
        return round(speed / self.rate_hz * 1e9)

    def due(self, topic: str, t_ns: int, speed: float) -> bool:
        last = self._last.get(topic)
        return topic in self.whole or last is None or t_ns - last >= self.gap_ns(speed)

    def sent(self, topic: str, t_ns: int) -> None:
        self._last[topic] = t_ns

    def reset(self) -> None:
        """Forget what was sent (after a seek: the first message of every topic is due)."""
        self._last.clear()


class PlaybackListener(SubscriptionListener):
    """The server's listener: Foxglove's playback controls go to :meth:`BagPlayer.control` (on the SDK's
    thread); ``subscribed`` is set at the first subscription of any client."""

    def __init__(self, player: BagPlayer) -> None:
        super().__init__()
        self.player = player

    def on_playback_control_request(self, playback_control_request) -> PlaybackState:
        return self.player.control(playback_control_request)


class BagPlayer:
    """Play the bag at ``bag`` to Foxglove at ``speed`` [x real time], ``rate_hz`` messages per wall second and
    topic at most (module docstring).  ``loop``: start again at the end.  ``playing``: False to start paused
    (until :meth:`play` or Foxglove's play).  ``log``: progress lines.  Use as a context manager (it holds the
    bag open); :meth:`serve` starts the server, :meth:`run` plays.
    """

    def __init__(self, bag: str | pathlib.Path, speed: float = 1.0, rate_hz: float = DEFAULT_RATE_HZ,
                 loop: bool = False, log: Log | None = None, playing: bool = True) -> None:
        self.path = pathlib.Path(bag)
        self.speed = check_speed(speed)
        self.decimator = Decimator(rate_hz)
        self.loop = bool(loop)
        self.log = log or _quiet
        self.reader = open_bag(self.path)
        self.start_ns = self.reader.start_time
        self.end_ns = self.reader.end_time - 1  # rosbags: "after the latest message"
        self.clock = PlaybackClock(self.start_ns, self.end_ns, self.speed, playing)
        self.listener = PlaybackListener(self)
        self.server = None
        self.channels: dict[str, object] = {}  # topic -> foxglove.Channel
        self.skipped: dict[str, str] = {}  # topic -> its message type the type store does not know
        self.sent = 0
        self.loops = 0
        self.ended = False
        self.interrupted = False
        self.wall_s = 0.0
        self._next_time = self._next_state = 0.0  # monotonic [s] of the next time / state broadcast

    def __enter__(self) -> BagPlayer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Close the bag (not the server: its owner closes it)."""
        self.clock.stop()
        self.reader.close()

    @property
    def duration_s(self) -> float:
        """The bag's duration [s], first to last message."""
        return (self.end_ns - self.start_ns) * 1e-9

    # ----------------------------------------------------------------------------------------------- controls
    def play(self) -> None:
        self.clock.play()

    def pause(self) -> None:
        self.clock.pause()

    def seek(self, t_ns: int) -> int:
        """Jump to bag time ``t_ns`` [ns] (clamped to the bag); the time jumped to."""
        return self.clock.seek(t_ns)

    def set_speed(self, speed: float) -> None:
        self.clock.set_speed(speed)

    def stop(self) -> None:
        """End playback from any thread: :meth:`run` returns."""
        self.clock.stop()

    def status(self) -> PlaybackStatus:
        if self.ended:
            return PlaybackStatus.Ended
        return PlaybackStatus.Playing if self.clock.playing else PlaybackStatus.Paused

    def state(self, did_seek: bool = False, request_id: str | None = None) -> PlaybackState:
        """The playback state Foxglove is told."""
        return PlaybackState(status=self.status(), current_time=self.clock.now_ns(), playback_speed=self.clock.speed,
                             did_seek=did_seek, request_id=request_id)

    def control(self, request) -> PlaybackState:
        """Apply Foxglove's request (``seek_time`` [ns] or None, ``playback_speed``, ``playback_command``) and
        answer with the new state.  A speed outside :data:`SPEED_RANGE` is clamped to it, with a log line."""
        if request.playback_command == PlaybackCommand.Pause:  # first: a paused seek lands where it was asked
            self.pause()
        if request.seek_time is not None:
            self.seek(request.seek_time)
        self._request_speed(request.playback_speed)
        if request.playback_command == PlaybackCommand.Play:
            self.play()
        return self.state(did_seek=request.seek_time is not None, request_id=request.request_id)

    def _request_speed(self, speed) -> None:
        lo, hi = SPEED_RANGE
        if speed is None or not speed > lo:  # also NaN
            self.log(f"view: speed {speed!r} requested; allowed: more than {lo:g} and at most {hi:g}; kept "
                     f"{self.clock.speed:g}")
            return
        if speed > hi:
            self.log(f"view: speed {speed:g} requested; allowed: at most {hi:g}; playing at {hi:g}")
        self.set_speed(min(float(speed), hi))

    # ----------------------------------------------------------------------------------------------- serving
    def serve(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT) -> LiveServer:
        """Start the Foxglove WebSocket server on ``host:port`` (0: any free port) with the bag's time range and
        the playback controls (ValueError for an address it cannot listen on)."""
        check_endpoint(host, port, "--port PORT")
        return LiveServer(f"mrs view {self.path.name}", host, port, time=True,
                          playback_range=(self.start_ns, self.end_ns), listener=self.listener)

    def open_channels(self, server) -> list:
        """One channel per topic on ``server``; the connections to play.  A topic of a type the type store does
        not know is skipped (logged); ValueError when no topic is left."""
        conns = []
        for conn in self.reader.connections:
            if conn.topic in self.skipped:
                continue
            if conn.topic not in self.channels:
                try:
                    self.channels[conn.topic] = server.channel(conn.topic, conn.msgtype)
                except TypesysError:
                    self.skipped[conn.topic] = conn.msgtype
                    self.log(f"view: topic {conn.topic} skipped: its type {conn.msgtype} is not in the ROS 2 Jazzy "
                             "type store")
                    continue
            conns.append(conn)
        if not conns:
            raise ValueError(f"bag '{self.path}': no topic has a message type of the ROS 2 Jazzy type store "
                             f"({', '.join(f'{t}: {m}' for t, m in self.skipped.items())}); nothing to play")
        return conns

    def wait_for_client(self, server, poll_s: float = 0.2) -> None:
        """Advertise the channels and wait until a client subscribes to one, so playback starts when someone
        watches, not before Foxglove has connected (Ctrl-C stops the wait)."""
        self.server = server
        self.open_channels(server)
        self.log(f"view: waiting for a client on {server.url} (Foxglove: Open connection > Foxglove WebSocket; "
                 "Ctrl-C to stop)")
        server.wait_for_client(poll_s=poll_s)

    def run(self, server) -> dict:
        """Play the bag on ``server`` (:meth:`serve`, or any object with its ``channel``, ``broadcast_time``,
        ``url`` and ``port``) until its end (every loop's, with ``loop``: until :meth:`stop` or Ctrl-C); the
        result (:meth:`result`)."""
        self.server = server
        conns = self.open_channels(server)
        self.log(f"view {self.path}: {server.url} (Foxglove: Open connection > Foxglove WebSocket), "
                 f"{len(self.channels)} topics ({', '.join(sorted(self.channels))}), {self.duration_s:.3f} s of bag "
                 f"at {self.clock.speed:g}x, at most {self.decimator.rate_hz:g} messages/s per topic"
                 + (", looped" if self.loop else ""))
        self.clock.seek(self.start_ns)  # bag time starts now, not when the player was made
        t0 = time.monotonic()
        try:
            self._play(conns)
            self.wall_s = time.monotonic() - t0
            if self.ended:
                self._finish()
        except KeyboardInterrupt:
            self.wall_s = time.monotonic() - t0
            self.interrupted = True
            self.log("view: interrupted")
        self.log(f"view: {self.sent} of {self.reader.message_count} messages sent in {self.wall_s:.2f} s"
                 + (f", {self.loops} loops" if self.loops else ""))
        return self.result()

    def result(self) -> dict:
        return {"bag": str(self.path), "url": getattr(self.server, "url", None),
                "port": getattr(self.server, "port", None), "topics": sorted(self.channels),
                "skipped_topics": dict(self.skipped), "messages_sent": self.sent,
                "messages_in_bag": self.reader.message_count, "duration_s": self.duration_s, "wall_s": self.wall_s,
                "speed": self.speed, "rate_hz": self.decimator.rate_hz, "loops": self.loops,
                "interrupted": self.interrupted}

    # ----------------------------------------------------------------------------------------------- the loop
    def _play(self, conns: list) -> None:
        """Pass after pass through the bag (one without ``loop``), following seeks, until the end or a stop."""
        self._broadcast_state()
        while self._play_pass(conns):
            if not self.loop:
                self.ended = True
                return
            self.loops += 1
            self.clock.seek(self.start_ns)
            self._broadcast_state(did_seek=True)

    def _play_pass(self, conns: list) -> bool:
        """Play from the last seek (the start, at first) to the end, again from the time sought after each seek;
        False when stopped."""
        while True:
            start, generation = self.clock.seek_point()
            self.decimator.reset()
            outcome = self._play_from(conns, start, generation)
            if outcome != "seek":
                return outcome == "end"

    def _play_from(self, conns: list, start_ns: int, generation: int) -> str:
        """Send the due messages logged from ``start_ns`` on, each at its time: "end", "seek" or "stop"."""
        decimator, clock = self.decimator, self.clock
        for conn, t_ns, raw in self.reader.messages(connections=conns, start=start_ns):
            if not decimator.due(conn.topic, t_ns, clock.speed):
                continue
            if not self._wait(t_ns, generation):
                return self._why(generation)
            self.channels[conn.topic].log(raw, log_time=t_ns)
            decimator.sent(conn.topic, t_ns)
            self.sent += 1
            self._tick()
        return "end" if self._wait(self.end_ns, generation) else self._why(generation)

    def _why(self, generation: int) -> str:
        return "stop" if self.clock.stopped else "seek" if self.clock.generation != generation else "end"

    def _wait(self, t_ns: int, generation: int) -> bool:
        """Sleep until bag time ``t_ns``, broadcasting the time meanwhile; False after a seek or a stop."""
        while not self.clock.wait_until(t_ns, generation, MAX_WAIT_S):
            if self.clock.stopped or self.clock.generation != generation:
                return False
            self._tick()
        return True

    def _tick(self) -> None:
        """Broadcast the bag time (every :data:`TIME_PERIOD_S`) and the state (every :data:`STATE_PERIOD_S`)."""
        now = time.monotonic()
        if now >= self._next_time:
            self._next_time = now + TIME_PERIOD_S
            self.server.broadcast_time(self.clock.now_ns())
        if now >= self._next_state:
            self._broadcast_state()

    def _broadcast_state(self, did_seek: bool = False) -> None:
        self._next_state = time.monotonic() + STATE_PERIOD_S
        self.server.broadcast_playback_state(self.state(did_seek=did_seek))

    def _finish(self) -> None:
        """At the end: the last time and the Ended state, then a linger so the SDK sends what it queued."""
        self.server.broadcast_time(self.end_ns)
        self._broadcast_state()
        time.sleep(LINGER_S)


def view_bag(bag: str | pathlib.Path, speed: float = 1.0, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
             rate_hz: float = DEFAULT_RATE_HZ, loop: bool = False, log: Log | None = None,
             wait: bool = True) -> dict:
    """``mrs view``: serve the bag at ``bag`` to Foxglove on ``host:port`` at ``speed`` [x real time], at most
    ``rate_hz`` messages per wall second and topic, from the first client's subscription (``wait``; else at
    once) until its end (``loop``: until Ctrl-C); the result:
    bag, url, port, topics, skipped_topics, messages_sent, messages_in_bag, duration_s (bag), wall_s, speed,
    rate_hz, loops, interrupted.  Every argument is checked before the server starts."""
    check_speed(speed)
    check_rate(rate_hz)
    check_endpoint(host, port, "--port PORT")
    with BagPlayer(bag, speed=speed, rate_hz=rate_hz, loop=loop, log=log) as player:
        server = player.serve(host, port)
        try:
            if wait:
                try:
                    player.wait_for_client(server)
                except KeyboardInterrupt:
                    player.interrupted = True
                    return player.result()
            return player.run(server)
        finally:
            server.close()
