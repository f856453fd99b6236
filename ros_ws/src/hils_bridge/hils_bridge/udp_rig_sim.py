"""``udp_rig_sim``: a real-time I/O target serving PROTOCOL.md with the simulated rig inside.

It stands in for the rig controller of thesis Sec. 6.2 so the bridge's UDP path can be run and
tested end to end (over loopback, or across machines).  It reads the *bridge's* parameters (a
ROS 2 params file, e.g. the one the graph runner writes for the damper node) and takes the
other end of the link: it binds to the bridge's ``udp.peer`` and answers only the bridge's
``udp.bind``.  The rig (``rig.*``), its specimen (``model`` and its parameters), the
calibration, ``h``, ``mode`` and ``udp.key_file`` are the same as the bridge's, so the UDP path
computes what the in-process ``sim`` backend computes::

    udp_rig_sim --params-file damper.params.yaml [--node damper]
    udp_rig_sim --bind 127.0.0.1:47001 --peer 127.0.0.1:47002 --h 0.001 --mode lockstep

lockstep: one rig step per new demand; a retransmitted demand is answered from the cache.
realtime: the rig runs on its own clock at ``h``, holding the newest demand; with no demand for
``--stale-s`` it goes to its safe state and flags DEMAND_STALE.  SIGINT/SIGTERM print the
counters and exit 0.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time

import numpy as np
import yaml

from hils_bridge import models, protocol
from hils_bridge.backends import BackendError, parse_address
from hils_bridge.calibration import CalibrationError, load_calibration
from hils_bridge.chain import specimen_params
from hils_bridge.link import PeerLink
from hils_bridge.protocol import DemandFlag, Status
from hils_bridge.servo_rig import RigStation
from mr_core.block import ParameterError, resolve_params


def _bridge_params(path: str | None, node: str | None) -> dict:
    if not path:
        return {}
    doc = yaml.safe_load(open(path)) or {}
    name = node or next(iter(doc), None)
    if name not in doc or "ros__parameters" not in (doc[name] or {}):
        raise ParameterError(f"{path}: no '{node or '<node>'}: ros__parameters:' section")
    return dict(doc[name]["ros__parameters"])


class RigServer:
    """The UDP target: a :class:`RigStation` behind a socket bound to ``bind``, serving ``peer``."""

    def __init__(self, station: RigStation, specimen_params: dict, bind, peer, h: float, key: bytes | None,
                 realtime: bool, stale_s: float) -> None:
        self.station, self.specimen_params = station, specimen_params
        self.h, self.key, self.realtime, self.stale_s = h, key, realtime, stale_s
        self.link = PeerLink(bind, peer, key, protocol.DEMAND)
        self.steps = self.retransmits = self.stale_events = 0
        self.seq = 0
        self.stopping = False

    def prepare(self) -> None:
        """Rig at rest, its loop discretised and its specimen's kernel compiled: ready to answer at once."""
        self.station.reset(self.specimen_params, 1)
        self.station.rig._discretise(self.h)

    def serve(self) -> None:
        self._cache: bytes | None = None
        self._cache_seq = None
        if self.realtime:
            self._serve_realtime()
        else:
            self._serve_lockstep()

    def _step(self, d, stale: bool = False) -> bytes:
        m = self.station.step(np.array([d.displacement]), np.array([d.current]), self.h,
                              safe=bool(d.flags & DemandFlag.SAFE) or stale, estop=bool(d.flags & DemandFlag.ESTOP))
        self.steps += 1
        self.seq = (self.seq + 1) % 2**32
        status = int(m["status"][0]) | (Status.DEMAND_STALE if stale else 0)
        return protocol.encode_measurement(protocol.Measurement(
            seq=self.seq, stamp_ns=time.monotonic_ns(), ack_seq=d.seq, status=status,
            displacement=float(m["displacement"][0]), force=float(m["force"][0]), current=float(m["current"][0])),
            self.key)

    def _serve_lockstep(self) -> None:
        while not self.stopping:
            d = self.link.receive(0.2)
            if not d:
                continue
            if d.seq == self._cache_seq:
                self.retransmits += 1  # a lost answer: resend it, do not step again
            else:
                self._cache, self._cache_seq = self._step(d), d.seq
            self.link.send(self._cache)

    def _serve_realtime(self) -> None:
        newest, newest_at = None, time.monotonic()
        tick = time.monotonic()
        while not self.stopping:
            while (d := self.link.receive(0.0)) is not None:
                if d:
                    newest, newest_at = d, time.monotonic()
            stale = time.monotonic() - newest_at > self.stale_s
            if stale and newest is not None:
                self.stale_events += 1
            hold = newest or protocol.Demand(seq=0, stamp_ns=0, displacement=0.0, current=0.0)
            self.link.send(self._step(hold, stale=stale or newest is None))
            tick += self.h
            time.sleep(max(0.0, tick - time.monotonic()))

    def stats(self) -> dict:
        return {"steps": self.steps, "retransmits_answered": self.retransmits, "foreign": self.link.foreign,
                "stale_ticks": self.stale_events, **self.link.counters.as_dict()}


def build(argv=None) -> tuple[RigServer, dict]:
    ap = argparse.ArgumentParser(prog="udp_rig_sim", description=__doc__.split("\n\n")[0])
    ap.add_argument("--params-file", help="the bridge's ROS 2 params file")
    ap.add_argument("--node", help="node section of the params file (default: the first)")
    ap.add_argument("--bind", help="address to serve on (default: the bridge's udp.peer)")
    ap.add_argument("--peer", help="the bridge's address (default: the bridge's udp.bind)")
    ap.add_argument("--h", type=float, help="rig step, s (default: the bridge's h)")
    ap.add_argument("--mode", choices=("lockstep", "realtime"), help="default: the bridge's mode")
    ap.add_argument("--stale-s", type=float, default=0.05, help="realtime: safe state after this long without demand")
    args, _ros_args = ap.parse_known_args(argv)
    given = _bridge_params(args.params_file, args.node)
    bridge_models, node_params = models.MODELS["damper"], models.NODE_PARAMS["damper"]
    model = given.pop("model", next(iter(bridge_models)))
    if model not in bridge_models:
        raise ParameterError(f"model = {model!r} is invalid; allowed: {', '.join(bridge_models)}")
    block_cls = bridge_models[model]
    node_specs = {s.name: s for s in node_params}
    node = resolve_params(node_params, {k: v for k, v in given.items() if k in node_specs}, "udp_rig_sim")
    block_names = {s.name for s in block_cls.PARAMS}
    params = resolve_params(block_cls.PARAMS, {k: v for k, v in given.items() if k in block_names}, "udp_rig_sim")
    h = args.h or float(given.get("h", 1e-3))
    mode = args.mode or given.get("mode", "lockstep")
    key = protocol.load_key(node["udp.key_file"]) if node["udp.key_file"] else None
    bind = parse_address(args.bind or node["udp.peer"], "--bind")
    peer = parse_address(args.peer or node["udp.bind"], "--peer")
    specimen = specimen_params(block_cls.SPECIMEN, params)
    rig = {k: v for k, v in params.items() if k.startswith("rig.")}
    station = RigStation(load_calibration(params["calibration_file"]), rig, block_cls.SPECIMEN())
    server = RigServer(station, specimen, bind, peer, h, key, mode == "realtime", args.stale_s)
    peer = server.link.peer
    return server, {"bind": f"{bind[0]}:{bind[1]}", "peer": f"{peer[0]}:{peer[1]}", "h": h, "mode": mode,
                    "specimen": model}


def main(argv=None) -> int:
    try:
        server, info = build(argv)
    except (ParameterError, CalibrationError, BackendError, ValueError, OSError) as exc:
        print(f"udp_rig_sim: error: {exc}", file=sys.stderr)
        return 2

    def stop(*_):
        server.stopping = True

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    server.prepare()
    print(f"udp_rig_sim: serving {json.dumps(info)}", file=sys.stderr, flush=True)  # the runner waits for it
    server.serve()
    print(f"udp_rig_sim: stopped {json.dumps(server.stats())}", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
