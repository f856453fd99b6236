"""I/O backends of the HILS bridge: one small interface, two implementations.

A backend moves channel values (V or counts, :mod:`hils_bridge.calibration`) between the
bridge and a rig::

    backend.open()                        # configure: resources, no motion
    backend.start()                       # activate: the rig at rest, ready to move
    m = backend.exchange(x, i, h, safe, estop)  # one exchange step of h s: demands out, measurement in
    backend.close()                       # cleanup / shutdown
    backend.health()                      # key/values for /diagnostics

``SimBackend`` steps the simulated rig in-process (batched, so the offline engine can sweep
it); ``UdpBackend`` talks the versioned protocol of ``PROTOCOL.md`` to a real-time I/O target
(or to ``udp_rig_sim``).  Measurements are dicts of arrays: ``displacement``, ``force``,
``current`` (channel units) and ``status`` (:class:`hils_bridge.protocol.Status` flags).
"""

from __future__ import annotations

import time

import numpy as np

from hils_bridge import protocol
from hils_bridge.calibration import Calibration
from hils_bridge.link import PeerLink
from hils_bridge.protocol import DemandFlag
from hils_bridge.servo_rig import RigStation
from mr_core.block import Block


class BackendError(RuntimeError):
    """The rig I/O failed; the message says how."""


class SimBackend:
    """The servo-hydraulic rig model of Secs. 6.2-6.3 in-process, batched over specimens."""

    name = "sim"

    def __init__(self, calibration: Calibration, rig_params: dict, specimen: Block, specimen_params: dict,
                 n: int = 1) -> None:
        self.station = RigStation(calibration, rig_params, specimen)
        self.specimen_params, self.n = specimen_params, n
        self.exchanges = 0

    def open(self) -> None:
        """Nothing to open in-process."""

    def start(self) -> None:
        self.exchanges = 0
        self.station.reset(self.specimen_params, self.n)

    def exchange(self, x_raw, i_raw, h: float, safe: bool = False, estop: bool = False) -> dict:
        self.exchanges += 1
        return self.station.step(x_raw, i_raw, h, safe, estop)

    def close(self) -> None:
        """Nothing to close in-process."""

    def health(self) -> dict[str, str]:
        return {"backend": self.name, "exchanges": str(self.exchanges)}


def parse_address(text: str, what: str) -> tuple[str, int]:
    """'host:port' -> (host, port), with a clear error."""
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise BackendError(f"{what} = {text!r} is invalid; allowed: 'host:port' with port 1-65535, "
                           "e.g. '127.0.0.1:47001'")
    return host, int(port)


class UdpBackend:
    """The UDP protocol of PROTOCOL.md to a real-time I/O target, one demand -> one measurement.

    The socket is bound to ``bind`` (never to all interfaces unless configured so) and accepts
    datagrams only from ``peer``.  ``lockstep``: every exchange waits up to ``timeout_s`` for
    the measurement answering this demand and retransmits (same seq, RETRANSMIT flag) up to
    ``retries`` times; dropped, corrupted, foreign and stale packets are counted and survived.
    ``realtime``: the target runs its own loop; an exchange sends the demand and takes the
    newest measurement that has arrived, failing when none has for ``timeout_s``.
    """

    name = "udp"

    def __init__(self, bind: str, peer: str, timeout_s: float = 0.05, retries: int = 3, key: bytes | None = None,
                 lockstep: bool = True) -> None:
        self.bind, self.peer = parse_address(bind, "udp.bind"), parse_address(peer, "udp.peer")
        self.timeout_s, self.retries, self.key, self.lockstep = timeout_s, retries, key, lockstep
        self.link: PeerLink | None = None
        self.seq = 0
        self.sent = self.timeouts = self.retransmits = self.stale = 0
        self.last: dict | None = None  # newest measurement (realtime)
        self.last_rx = None
        self.rtt = []

    def open(self) -> None:
        try:
            self.link = PeerLink(self.bind, self.peer, self.key, protocol.MEASUREMENT)
        except OSError as exc:
            raise BackendError(f"cannot bind UDP {self.bind[0]}:{self.bind[1]} for peer "
                               f"{self.peer[0]}:{self.peer[1]}: {exc}") from None
        self.peer = self.link.peer

    def start(self) -> None:
        self._drain()
        self.last_rx = time.monotonic()

    def exchange(self, x_raw, i_raw, h: float, safe: bool = False, estop: bool = False) -> dict | None:
        """``h`` is the target's business (it runs its own configured step)."""
        self.seq = (self.seq + 1) % 2**32
        flags = (DemandFlag.SAFE if safe else 0) | (DemandFlag.ESTOP if estop else 0)
        demand = protocol.Demand(seq=self.seq, stamp_ns=time.monotonic_ns(), displacement=float(np.ravel(x_raw)[0]),
                                 current=float(np.ravel(i_raw)[0]), flags=int(flags))
        if not self.lockstep:
            self._send(demand)
            self._drain()
            silent = time.monotonic() - self.last_rx
            if silent > self.timeout_s:
                raise BackendError(f"no measurement from {self.peer[0]}:{self.peer[1]} for {silent * 1e3:.0f} ms "
                                   f"(> {self.timeout_s * 1e3:.0f} ms)")
            return self.last  # None until the target's first measurement: the bridge holds t0
        for attempt in range(self.retries + 1):
            if attempt:
                self.retransmits += 1
                demand = protocol.Demand(**{**demand.__dict__, "flags": demand.flags | DemandFlag.RETRANSMIT})
            t0 = time.monotonic()
            self._send(demand)
            m = self._await(self.seq, t0 + self.timeout_s)
            if m is not None:
                self.rtt.append(time.monotonic() - t0)
                del self.rtt[:-1000]
                return m
            self.timeouts += 1
        raise BackendError(f"no valid answer to demand {self.seq} from {self.peer[0]}:{self.peer[1]} after "
                           f"{self.retries + 1} attempts of {self.timeout_s * 1e3:.0f} ms")

    def _send(self, demand) -> None:
        try:
            self.link.send(protocol.encode_demand(demand, self.key))
            self.sent += 1
        except OSError as exc:
            raise BackendError(f"UDP send to {self.peer[0]}:{self.peer[1]} failed: {exc}") from None

    def _await(self, seq: int, deadline: float):
        while (left := deadline - time.monotonic()) > 0:
            m = self.link.receive(left)
            if m is None:
                return None
            if m is False:
                continue
            if m.ack_seq != seq:
                self.stale += 1
                continue
            return self._accept(m)
        return None

    def _drain(self) -> None:
        while (m := self.link.receive(0.0)) is not None:
            if m is not False:
                self._accept(m)

    def _accept(self, m) -> dict:
        self.last = {"displacement": np.array([m.displacement]), "force": np.array([m.force]),
                     "current": np.array([m.current]), "status": np.array([m.status], dtype=np.uint32)}
        self.last_rx = time.monotonic()
        return self.last

    def close(self) -> None:
        if self.link is not None:
            self.link.close()
            self.link = None

    def health(self) -> dict[str, str]:
        rtt = np.array(self.rtt) * 1e3 if self.rtt else np.zeros(1)
        bad = self.link.counters.as_dict() if self.link else {}
        return {"backend": self.name, "udp.bind": f"{self.bind[0]}:{self.bind[1]}",
                "udp.peer": f"{self.peer[0]}:{self.peer[1]}", "udp.sent": str(self.sent),
                "udp.timeouts": str(self.timeouts), "udp.retransmits": str(self.retransmits),
                "udp.foreign": str(self.link.foreign if self.link else 0), "udp.stale": str(self.stale),
                "udp.rtt_p50_ms": f"{np.median(rtt):.3f}", "udp.rtt_max_ms": f"{rtt.max():.3f}",
                **{f"udp.{k}": str(v) for k, v in bad.items()}}

