"""The UDP transport of PROTOCOL.md: one socket bound to a configured address, one peer.

Both ends use it: the bridge's ``udp`` backend (expecting MEASUREMENT packets) and the
``udp_rig_sim`` target (expecting DEMAND packets).  A datagram from any address other than the
configured peer is dropped and counted (``foreign``); a packet that does not decode is counted by
reason (:class:`hils_bridge.protocol.PacketCounters`).  Nothing here raises on bad input.
"""

from __future__ import annotations

import socket

from hils_bridge import protocol


def resolve(address: tuple[str, int]) -> tuple[str, int]:
    """(host, port) -> the (IPv4 address, port) datagrams from that peer carry."""
    return socket.getaddrinfo(*address, socket.AF_INET, socket.SOCK_DGRAM)[0][4]


class PeerLink:
    """A UDP socket bound to ``bind`` that accepts packets of type ``expect`` from ``peer`` only."""

    def __init__(self, bind: tuple[str, int], peer: tuple[str, int], key: bytes | None, expect: int) -> None:
        self.peer = resolve(peer)
        self.key, self.expect = key, expect
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(bind)
        except OSError:
            self.sock.close()
            raise
        self.counters = protocol.PacketCounters()
        self.foreign = 0

    def receive(self, timeout: float):
        """The next valid packet within ``timeout`` s (0: do not wait); None if nothing came, False if
        a datagram came but was foreign or bad (counted)."""
        self.sock.settimeout(timeout if timeout > 0 else 0.0)
        try:
            data, addr = self.sock.recvfrom(2048)
        except (BlockingIOError, TimeoutError):
            return None
        if addr != self.peer:
            self.foreign += 1
            return False
        packet = self.counters.decode(data, self.key, expect=self.expect)
        return packet if packet is not None else False

    def send(self, data: bytes) -> None:
        self.sock.sendto(data, self.peer)

    def close(self) -> None:
        self.sock.close()
