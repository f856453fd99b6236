"""The live view's server: ROS 2 topics over the Foxglove WebSocket protocol, served by the foxglove-sdk package.

A :class:`LiveServer` is a Foxglove WebSocket server (the SDK's, in Rust, on threads of its own) with one
channel per topic: message encoding ``cdr``, schema the topic's ROS 2 message definition (``ros2msg``, from the
ROS 2 Jazzy type store, as the bags carry it), so Foxglove decodes the graph's own messages, byte for byte what
rclpy puts on the wire.  No rclpy here: the live view node (:mod:`mr_bringup.live_view_node`) feeds it from the
running graph, the bag player (:mod:`mr_bringup.bag_view`) from a recorded bag.

The server listens on ``127.0.0.1`` unless told otherwise: the protocol has no authentication, and a client may
read every topic (SECURITY.md).  Data is decimated to a rate a viewer can draw (``DEFAULT_RATE_HZ`` per topic);
the bags keep every step.  Clients negotiate the WebSocket subprotocol ``foxglove.sdk.v1`` (foxglove-sdk 0.30.3
refuses a client that offers only the older ``foxglove.websocket.v1``).
"""

from __future__ import annotations

import errno
import socket
import threading
from dataclasses import dataclass

import foxglove
from foxglove import Capability
from foxglove.websocket import ServerListener

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
#: Messages per second and topic that reach the viewer (the 1 kHz loop's samples, decimated).
DEFAULT_RATE_HZ = 50.0
RATE_RANGE_HZ = (0.1, 1000.0)
#: What the live view logs once a viewer subscribed (``--live-wait``: the graph starts then; the runner reads it).
VIEWER_SUBSCRIBED = "a client subscribed; starting the graph"


def check_rate(rate_hz: float) -> float:
    lo, hi = RATE_RANGE_HZ
    if not lo <= rate_hz <= hi:
        raise ValueError(f"live view rate {rate_hz!r} Hz is invalid; allowed: {lo} to {hi} Hz per topic")
    return float(rate_hz)


def check_endpoint(host: str, port: int, option: str = "--live PORT") -> None:
    """Refuse an address the server could not listen on, before anything starts: a port outside 0..65535, a
    host that is not an address of this machine, or a port already in use (0: any free port); ``option`` is the
    command-line option that chooses another port."""
    if not 0 <= port <= 65535:
        raise ValueError(f"live view port {port} is invalid; allowed: 1 to 65535, or 0 for any free port")
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError as exc:
            why = (f"is in use; choose another with {option}" if exc.errno == errno.EADDRINUSE
                   else f"cannot be bound ({exc.strerror}); allowed: an address of this machine, e.g. 127.0.0.1")
            raise ValueError(f"live view address {host}:{port} {why}") from None


def ros2_schema(msgtype: str) -> foxglove.Schema:
    """The ``ros2msg`` schema of a ROS 2 message type (``std_msgs/msg/Float64``): its full definition, the
    definitions it depends on included, as ``ros2 bag record`` writes it."""
    from mr_analysis.bags import TYPESTORE  # the type store takes 0.3 s to load: not for every mrs command

    text, _ = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
    return foxglove.Schema(name=msgtype, encoding="ros2msg", data=text.encode())


class LiveServer:
    """A Foxglove WebSocket server on ``host:port`` (0: any free port) with CDR channels of ROS 2 types.

    ``time``: advertise the server's clock (``broadcast_time``), as a graph in sim time (lockstep) or a bag
    being played does.  ``playback_range`` (ns) and ``listener`` (a :class:`foxglove.websocket.ServerListener`):
    a player of recorded data that answers Foxglove's play, pause, seek and speed controls.
    """

    def __init__(self, name: str, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, time: bool = False,
                 playback_range: tuple[int, int] | None = None, listener=None) -> None:
        listener = listener if listener is not None else SubscriptionListener()
        self.listener = listener
        self.context = foxglove.Context()
        self.host = host
        try:
            self.server = foxglove.start_server(
                name=name, host=host, port=port, capabilities=[Capability.Time] if time or playback_range else [],
                supported_encodings=["cdr"], context=self.context, playback_time_range=playback_range,
                server_listener=listener)
        except RuntimeError as exc:  # the SDK's error for an address it cannot listen on
            raise ValueError(f"live view: cannot listen on {host}:{port}: {exc}") from None
        self.channels: dict[str, foxglove.Channel] = {}

    @property
    def port(self) -> int:
        return self.server.port

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}"

    def wait_for_client(self, stop=lambda: False, poll_s: float = 0.2) -> bool:
        """Block until a client subscribes to a channel (True), or ``stop()`` holds (False)."""
        while not self.listener.subscribed.wait(poll_s):
            if stop():
                return False
        return True

    def channel(self, topic: str, msgtype: str) -> foxglove.Channel:
        """The channel of ``topic`` (absolute ROS name), created on first use and advertised to every client."""
        ch = self.channels.get(topic)
        if ch is None:
            ch = self.channels[topic] = foxglove.Channel(topic, message_encoding="cdr", schema=ros2_schema(msgtype),
                                                         context=self.context)
        return ch

    def broadcast_time(self, t_ns: int) -> None:
        self.server.broadcast_time(t_ns)

    def broadcast_playback_state(self, state) -> None:
        """A player's state (:class:`foxglove.websocket.PlaybackState`) to every client."""
        self.server.broadcast_playback_state(state)

    def close(self) -> None:
        for ch in self.channels.values():
            ch.close()
        self.server.stop()


class SubscriptionListener(ServerListener):
    """The server's listener: ``subscribed`` is set at the first subscription of any client."""

    def __init__(self) -> None:
        self.subscribed = threading.Event()

    def on_subscribe(self, client, channel) -> None:
        self.subscribed.set()


@dataclass(frozen=True)
class LiveOptions:
    """Where and how fast a run is served to Foxglove (``mrs run --live [PORT] --live-host H --live-rate HZ``)."""

    port: int = DEFAULT_PORT
    host: str = DEFAULT_HOST
    rate_hz: float = DEFAULT_RATE_HZ
    wait: bool = False  # the graph starts once a client subscribes (``--live-wait``; composed layouts only)

    def check(self) -> None:
        check_rate(self.rate_hz)
        check_endpoint(self.host, self.port)

    def parameters(self, graph_topics: list[str], mode: str, h: float, steps: int) -> dict:
        """The live view node's parameters."""
        return {"topics": list(graph_topics), "mode": mode, "h": float(h), "steps": int(steps),
                "rate_hz": float(self.rate_hz),
                "host": self.host, "port": int(self.port), "wait_for_client": bool(self.wait)}
