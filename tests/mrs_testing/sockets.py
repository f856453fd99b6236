"""The sockets of this machine, from /proc/net: what a process has bound, what listens on a port."""

from __future__ import annotations

import os
import pathlib
from typing import NamedTuple

LISTEN = "0A"  # TCP state in /proc/net/tcp*


class Socket(NamedTuple):
    table: str  # udp, tcp or tcp6
    ip: str  # dotted IPv4; "::" or "ipv6:<hex>" for IPv6
    port: int
    state: str
    inode: str


def sockets(tables=("udp", "tcp", "tcp6")) -> list[Socket]:
    """Every socket of the given /proc/net tables, with its local address."""
    found = []
    for table in tables:
        path = pathlib.Path(f"/proc/net/{table}")
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            address, port_hex = fields[1].rsplit(":", 1)
            if len(address) == 8:
                ip = ".".join(str(int(address[i:i + 2], 16)) for i in (6, 4, 2, 0))
            else:
                ip = "::" if int(address, 16) == 0 else f"ipv6:{address}"
            found.append(Socket(table, ip, int(port_hex, 16), fields[3], fields[9]))
    return found


def bound_addresses(pid: int) -> set[str]:
    """Local addresses ``ip:port`` of the IPv4 UDP/TCP sockets process ``pid`` holds."""
    inodes = set()
    for fd in pathlib.Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    return {f"{s.ip}:{s.port}" for s in sockets(("udp", "tcp")) if s.inode in inodes}


def listening(port: int) -> set[str]:
    """The local addresses of the TCP sockets listening on ``port`` (IPv4 and IPv6)."""
    return {s.ip for s in sockets(("tcp", "tcp6")) if s.port == port and s.state == LISTEN}
