"""A Foxglove WebSocket client written from the published protocol (foxglove/ws-protocol), for the tests.

It negotiates ``foxglove.sdk.v1`` (current SDKs) or ``foxglove.websocket.v1`` (older ones), reads the
``serverInfo`` and ``advertise`` operations, subscribes to channels and decodes the binary frames:
``0x01`` message data (uint32 subscription id, uint64 log time [ns], payload) and ``0x02`` time (uint64 [ns]).
"""

from __future__ import annotations

import contextlib
import json
import socket
import struct
import time

from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidStatus
from websockets.sync.client import connect

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
MESSAGE_DATA, TIME = 0x01, 0x02
_DATA = struct.Struct("<BIQ")
_TIME = struct.Struct("<BQ")
CDR_LE = b"\x00\x01\x00\x00"


class FoxgloveClient:
    def __init__(self, url: str, timeout: float = 90.0, alive=lambda: True) -> None:
        """Connect to ``url``, retrying until the server listens (``timeout`` [s], while ``alive()``)."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                self._stack = contextlib.ExitStack()
                self.ws = self._stack.enter_context(connect(url, subprotocols=SUBPROTOCOLS, open_timeout=10,
                                                            max_size=None))
                break
            except (OSError, InvalidStatus, InvalidHandshake):
                if time.monotonic() > deadline or not alive():
                    raise
                time.sleep(0.1)
        self.subprotocol = self.ws.subprotocol
        self.server_info: dict = {}
        self.channels: dict[str, dict] = {}  # topic -> advertised channel
        self._subs: dict[int, str] = {}  # subscription id -> topic
        self.times: list[int] = []  # the server's time messages [ns]

    def read_until(self, done, timeout: float = 60.0) -> None:
        """Read control messages (and any data, which is dropped) until ``done(self)``."""
        deadline = time.monotonic() + timeout
        while not done(self):
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"server info {bool(self.server_info)}, channels {sorted(self.channels)}")
            self._handle(self.ws.recv(timeout=left))

    def _handle(self, frame) -> tuple[str, int, bytes] | None:
        if isinstance(frame, str):
            op = json.loads(frame)
            if op["op"] == "serverInfo":
                self.server_info = op
            elif op["op"] == "advertise":
                self.channels.update({c["topic"]: c for c in op["channels"]})
            elif op["op"] == "unadvertise":
                gone = set(op["channelIds"])
                self.channels = {t: c for t, c in self.channels.items() if c["id"] not in gone}
            return None
        if frame[0] == MESSAGE_DATA:
            _, sub, log_ns = _DATA.unpack_from(frame)
            return self._subs.get(sub, ""), log_ns, bytes(frame[_DATA.size:])
        if frame[0] == TIME:
            self.times.append(_TIME.unpack_from(frame)[1])
        return None

    def subscribe(self, *topics: str) -> None:
        subs = []
        for topic in topics:
            sid = len(self._subs) + 1
            self._subs[sid] = topic
            subs.append({"id": sid, "channelId": self.channels[topic]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def collect(self, seconds: float, first_timeout: float = 60.0,
                until=lambda: False) -> dict[str, list[tuple[int, bytes, float]]]:
        """Messages of the subscribed topics for ``seconds`` of wall time from the first one (or until the server
        closes, or ``until()`` holds while nothing arrives): topic -> [(log time ns, payload, arrival monotonic s)]."""
        got: dict[str, list] = {t: [] for t in self._subs.values()}
        start = None
        deadline = time.monotonic() + first_timeout
        while True:
            now = time.monotonic()
            end = deadline if start is None else start + seconds
            if now >= end:
                break
            try:
                item = self._handle(self.ws.recv(timeout=min(end - now, 0.3)))
            except TimeoutError:
                if until() or time.monotonic() >= end:
                    break
                continue
            except ConnectionClosed:  # the server closed (the run ended)
                break
            if item is not None and item[0] in got:
                start = start if start is not None else time.monotonic()
                got[item[0]].append((item[1], item[2], time.monotonic()))
        return got

    def close(self) -> None:
        self._stack.close()


def float64(payload: bytes) -> float:
    """A std_msgs/Float64 from its CDR (little-endian encapsulation, then the double)."""
    assert payload[:4] == CDR_LE and len(payload) == 12, payload
    return struct.unpack_from("<d", payload, 4)[0]


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
