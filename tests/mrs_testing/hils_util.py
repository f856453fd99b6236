"""Helpers of the HILS tests: free UDP ports, a lossy UDP relay, driving the bridge block."""

from __future__ import annotations

import socket
import threading

import numpy as np

from hils_bridge.chain import HilsBridge


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LossyLink:
    """A UDP relay between the bridge and the target that drops, corrupts and duplicates packets.

    ``faults`` maps (direction, packet number) -> "drop" | "corrupt" | "duplicate"; direction is
    "demand" (bridge -> target) or "measurement".
    """

    def __init__(self, target: tuple, faults: dict) -> None:
        self.target, self.faults = target, faults
        self.to_bridge = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.to_bridge.bind(("127.0.0.1", 0))   # the bridge's peer
        self.to_target = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.to_target.bind(("127.0.0.1", 0))   # the target's peer
        self.bridge = None
        self.count = {"demand": 0, "measurement": 0}
        self.done = False
        self.threads = [threading.Thread(target=self._relay, args=a, daemon=True)
                        for a in ((self.to_bridge, self.to_target, "demand"),
                                  (self.to_target, self.to_bridge, "measurement"))]
        for t in self.threads:
            t.start()

    def _relay(self, rx: socket.socket, tx: socket.socket, direction: str) -> None:
        rx.settimeout(0.1)
        while not self.done:
            try:
                data, addr = rx.recvfrom(2048)
            except TimeoutError:
                continue
            if direction == "demand":
                self.bridge = addr
            self.count[direction] += 1
            fault = self.faults.get((direction, self.count[direction]))
            dest = self.target if direction == "demand" else self.bridge
            if fault == "drop":
                continue
            if fault == "corrupt":
                data = data[:30] + bytes([data[30] ^ 0x10]) + data[31:]
            tx.sendto(data, dest)
            if fault == "duplicate":
                tx.sendto(data, dest)

    def close(self) -> None:
        self.done = True
        for t in self.threads:
            t.join()
        self.to_bridge.close()
        self.to_target.close()


def drive(block: HilsBridge, steps: int = 300, h: float = 1e-3) -> np.ndarray:
    t = np.arange(steps) * h
    x, v = 0.004 * np.sin(2 * np.pi * 5 * t), 0.004 * 2 * np.pi * 5 * np.cos(2 * np.pi * 5 * t)
    current = 0.5 + 0.5 * np.sign(np.sin(2 * np.pi * 3 * t))
    return np.array([block.step({"damper/displacement": x[k:k + 1], "damper/velocity": v[k:k + 1],
                                 "damper/current_cmd": current[k:k + 1]}, h)["damper/force"][0]
                     for k in range(steps)])
