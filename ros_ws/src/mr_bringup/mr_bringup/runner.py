"""Run a scenario as a ROS 2 graph: the nodes composed in the graph container, or one process per node.

The runner writes the nodes' params files, starts the executables that ``colcon build`` installed
(``install/<pkg>/lib/<pkg>/<exe>``, where ``ros2 run`` looks): the graph container
(``graph_container``, hosting the nodes and the recorder; the default, DESIGN 4) and a process for
each node that leaves it (``graph.process``, ``--process per-node``, ``MRS_PREFIX_<node>``), waits
for the pacer to finish (or any node to fail), lets the recorder complete the bag, then stops every
process with SIGINT (SIGKILL after a grace period).  In lockstep a node that dies fails the run (the
graph cannot go on); in realtime it is a fault the graph must survive, as on hardware: the run goes
on (the damper or bridge watchdog applies its fail-safe current), and the process's death and the
safety reactions the nodes publish on ``/mrs/events`` (stale inputs, fail-safe, safe state,
recovery; recorded in the bag) are reported as events.  Every node writes its end-of-run figures
to ``<logs>/<node>.json`` (:attr:`GraphRun.summaries`).  ``MRS_PREFIX_<node>`` in the environment
wraps that node's command (``ip netns exec ns``, a container runtime), e.g. to put the controller
on the far side of a network link.  The ROS_DOMAIN_ID comes from the environment when set,
otherwise a free one is claimed with a lock file; discovery stays on localhost unless
ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise.  A failed run leaves no bag that looks good: the
partial bag is renamed ``<bag>.failed``.
"""

from __future__ import annotations

import fcntl
import json
import os
import pathlib
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

import yaml

from mr_bringup.live_view import VIEWER_SUBSCRIBED
from mr_bringup.scenario import NodeSpec, Scenario
from mr_core import topics
from mr_sim.dataflow import schedule_of

GRACE_S = 5.0


class GraphError(RuntimeError):
    """The graph run failed; the message says which node and why."""


@dataclass
class GraphRun:
    bag: pathlib.Path
    logs: pathlib.Path
    domain_id: int
    wall_s: float
    events: list[dict] = field(default_factory=list)  # {"t_s", "t_wall_s", "node", "kind", "event"}, t_s from the
    # start of the run, t_wall_s the wall clock (a process death: t_s only)
    summaries: dict[str, dict] = field(default_factory=dict)  # node -> its end-of-run figures


def install_dir() -> pathlib.Path:
    """The colcon install space (``MRS_INSTALL`` or the first AMENT_PREFIX_PATH entry's parent)."""
    if os.environ.get("MRS_INSTALL"):
        return pathlib.Path(os.environ["MRS_INSTALL"])
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if not prefixes:
        raise GraphError("no ROS workspace is sourced: run through ./mrs, or source ros_ws/install/setup.bash")
    return pathlib.Path(prefixes[0]).parent


def executable(package: str, exe: str) -> pathlib.Path:
    path = install_dir() / package / "lib" / package / exe
    if not os.access(path, os.X_OK):
        raise GraphError(f"executable '{exe}' of package '{package}' not found at {path}; rebuild with ./mrs build")
    return path


def claim_domain_id() -> tuple[int, object | None]:
    """ROS_DOMAIN_ID from the environment, else the first id in 1..101 no other mrs run holds."""
    if os.environ.get("ROS_DOMAIN_ID"):
        return int(os.environ["ROS_DOMAIN_ID"]), None
    lock_dir = pathlib.Path(tempfile.gettempdir()) / "mrs-domains"
    lock_dir.mkdir(exist_ok=True)
    start = os.getpid() % 100
    for i in range(101):
        domain = 1 + (start + i) % 101
        fh = open(lock_dir / f"{domain}.lock", "w")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, fh
        except OSError:
            fh.close()
    raise GraphError("no free ROS_DOMAIN_ID in 1..101; set ROS_DOMAIN_ID explicitly")


def peer_counts(scenario: Scenario, recording: bool) -> dict[str, int]:
    """Expected subscriber count of every published topic (consumers + recorder)."""
    counts: dict[str, int] = {}
    for spec in scenario.nodes.values():
        for t in spec.outputs:
            counts[topics.absolute(t)] = int(recording)
    for spec in scenario.nodes.values():
        for t in spec.inputs:
            if topics.absolute(t) in counts:  # an optional input nobody publishes is not subscribed
                counts[topics.absolute(t)] += 1
    sources = sum(spec.role == "source" for spec in scenario.nodes.values())
    # /clock: explicit subscriptions (sources, recorder) + every node's sim-time TimeSource.
    counts[topics.CLOCK_TOPIC] = sources + int(recording) + len(scenario.nodes)
    return counts


def graph_tokens(scenario: Scenario) -> dict[str, list[str]]:
    """Each node's ``lockstep.tokens``: where the graph's schedule (:mod:`mr_sim.dataflow`) puts the tokens that open
    its loops of direct-feedthrough blocks, with their publishers' outputs at rest."""
    schedule = schedule_of(scenario)
    at_rest = {}
    publisher = {t: name for name, spec in scenario.nodes.items() for t in spec.outputs}
    for name in {publisher[e.topic] for e in schedule.tokens}:
        spec = scenario.nodes[name]
        block = spec.block_cls()
        known = {s.name for s in block.PARAMS}
        at_rest.update({spec.wire(t): float(v[0])
                        for t, v in block.reset({k: v for k, v in spec.params.items() if k in known}, 1).items()})
    return {name: schedule.tokens_of(name, at_rest) for name in scenario.nodes}


def remap_args(scenario: Scenario, names) -> list[str]:
    """ROS remapping arguments of the nodes ``names`` (``graph.remap``): ``-r node:topic:=graph_topic``, each rule
    for its node only, so one container's arguments hold every node's."""
    return [a for n in names for t, w in scenario.nodes[n].remap.items() for a in ("-r", f"{n}:{t}:={w}")]


def node_parameters(spec: NodeSpec, scenario: Scenario, peers: dict[str, int],
                    tokens: dict[str, list[str]] | None = None) -> dict:
    outputs = [topics.absolute(t) for t in spec.outputs]
    if spec.role == "pacer":
        outputs.append(topics.CLOCK_TOPIC)
    params = {
        "model": spec.model,
        "mode": scenario.mode,
        "h": scenario.h,
        "use_sim_time": scenario.mode == "lockstep",
        "lockstep.peers": [f"{t}={peers[t]}" for t in outputs],
        "lockstep.tokens": (tokens or {}).get(spec.name) or [""],
        "inputs.optional": [t for t in spec.block_cls.OPTIONAL if spec.wire(t) in scenario.topics()] or [""],
        **{k: _ros_value(v) for k, v in spec.params.items()},
    }
    if spec.role == "pacer" or (spec.role == "source" and scenario.mode == "realtime"):
        params["steps"] = scenario.steps
    if spec.kind.lifecycle:
        params["autostart"] = True  # the runner is the lifecycle manager (as nav2's autostart)
    return params


def _ros_value(v):
    if hasattr(v, "tolist"):
        v = v.tolist()
    return v


def write_params(path: pathlib.Path, nodes: dict[str, dict]) -> pathlib.Path:
    """A ROS 2 params file with one section per node (each node takes its own by name)."""
    path.write_text(yaml.safe_dump({n: {"ros__parameters": p} for n, p in nodes.items()}, sort_keys=False))
    return path


def run_graph(scenario: Scenario, bag: pathlib.Path, storage: str = "mcap", log=print,
              observe=None, compression: str | None = None, metadata: dict[str, str] | None = None,
              net=None, live=None) -> GraphRun:
    """Run the scenario's graph and record ``bag``; raise :class:`GraphError` on failure.

    ``compression`` is the bag's MCAP chunk compression ("none", "zstd" or "lz4"; None: zstd for mcap, none for
    sqlite3) and ``metadata`` its provenance (str -> str, :class:`mr_analysis.bags.BagWriter`).

    The process layout is the scenario's (``graph.process``, :meth:`Scenario.with_process`):
    composed, the graph container hosts every node (and the recorder) but those given a process
    of their own (``own_process``, or ``MRS_PREFIX_<node>`` in the environment); per-node, every
    node and the recorder run their own executables.  ``observe(pids, elapsed_s)`` is called about
    once a second while the graph runs, with the pid of every process (e.g. to sample memory).
    ``net`` (:class:`mr_bringup.net_profile.NetPlan`, ``--net-profile``) gives every process its Fast DDS
    profile (TCPv4 with TLS) and a listening port of its own; without it discovery stays on localhost.
    ``live`` (:class:`mr_bringup.live_view.LiveOptions`, ``--live``) adds the live view node (``live_view``), in
    the container when there is one: Foxglove connects to it while the graph runs.
    """
    from mr_analysis.bags import resolve_compression

    bag = pathlib.Path(bag)
    if bag.exists():
        raise GraphError(f"bag '{bag}' already exists; choose another --bag or remove it")
    try:
        compression = resolve_compression(storage, compression)
        if live is not None:
            live.check()  # a busy port is refused before anything starts
    except ValueError as exc:
        raise GraphError(str(exc)) from None
    bag.parent.mkdir(parents=True, exist_ok=True)
    domain, lock = claim_domain_id()
    logs = pathlib.Path(tempfile.mkdtemp(prefix=f"mrs-{scenario.name}-"))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1", MRS_SUMMARY_DIR=str(logs))
    if net is None:
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    def env_of(process: str, node: str | None = None) -> dict:
        return env if net is None else net.env(process, node, env, logs)
    peers = peer_counts(scenario, recording=True)
    procs: dict[str, subprocess.Popen] = {}
    t0, wall_t0 = time.monotonic(), time.time()
    try:
        rec_params = {"bag": str(bag), "topics": [topics.absolute(t) for t in scenario.topics()],
                      "mode": scenario.mode, "h": scenario.h, "steps": scenario.steps, "storage": storage,
                      "compression": compression, "metadata": json.dumps(metadata) if metadata else ""}
        tokens = graph_tokens(scenario)
        params = {"recorder": rec_params, **{name: node_parameters(spec, scenario, peers, tokens)
                                              for name, spec in scenario.nodes.items()}}
        if live is not None:
            params[LIVE_VIEW] = live.parameters(rec_params["topics"], scenario.mode, scenario.h, scenario.steps)
        pfiles = {name: write_params(logs / f"{name}.params.yaml", {name: p}) for name, p in params.items()}
        layout = process_layout(scenario, env, live is not None)
        apart = [n for n in layout["own"] if n != "recorder"]
        if live is not None and live.wait and apart:
            raise GraphError(f"--live-wait needs every node in the graph container (it builds them once a viewer "
                             f"has subscribed); in processes of their own: {', '.join(apart)}")
        if net is not None:
            net.check_layout(layout["own"], {n for n in layout["own"] if env.get(f"MRS_PREFIX_{n}")})
        for node, (package, exe) in scenario.companions.items():  # e.g. the bridge's UDP rig target
            procs[f"{node}.{exe}"] = _spawn(executable(package, exe), ["--params-file", str(pfiles[node])],
                                            logs / f"{node}.{exe}.log", env_of(f"{node}.{exe}"))
            _wait_serving(procs[f"{node}.{exe}"], logs / f"{node}.{exe}.log", exe)
        if layout[CONTAINER]:
            hosted = [n for n in layout[CONTAINER] if n in scenario.nodes]
            args = [f"{n}={scenario.nodes[n].kind.node_class}" for n in hosted]
            args += ["--recorder"] if "recorder" in layout[CONTAINER] else []
            args += ["--live"] if LIVE_VIEW in layout[CONTAINER] else []
            pfile = write_params(logs / "container.params.yaml", {n: params[n] for n in layout[CONTAINER]})
            procs[CONTAINER] = _spawn(executable("mr_bringup", "graph_container"),
                                      [*args, "--ros-args", "--params-file", str(pfile),
                                       *remap_args(scenario, hosted)], logs / "container.log", env_of(CONTAINER))
        for name in layout["own"]:
            exe = (executable("mr_bringup", "bag_recorder") if name == "recorder"
                   else executable("mr_bringup", "live_view") if name == LIVE_VIEW
                   else executable(scenario.nodes[name].package, scenario.nodes[name].executable))
            procs[name] = _spawn(exe, ["--ros-args", "-r", f"__node:={name}", "--params-file", str(pfiles[name]),
                                       *remap_args(scenario, [name] if name in scenario.nodes else [])],
                                 logs / f"{name}.log", env_of(name, name),
                                 prefix=shlex.split(env.get(f"MRS_PREFIX_{name}", "")))
        where = {**{n: CONTAINER for n in layout[CONTAINER]}, **{n: n for n in layout["own"]}}
        log(f"graph '{scenario.name}' started: {len(procs)} processes ({scenario.process}"
            + (f", own process: {', '.join(sorted(layout['own']))}" if layout[CONTAINER] and layout["own"] else "")
            + f"), ROS_DOMAIN_ID={domain}, logs in {logs}"
            + (f"; Fast DDS over TCPv4 with TLS: {net.describe()}" if net is not None else ""))
        if live is not None:
            where_url = f"ws://{live.host}:{live.port}" if live.port else f"a free port of {live.host} (see the log)"
            log(f"live view on {where_url}: Foxglove > Open connection > Foxglove WebSocket; layout: {LAYOUT_HINT}")
        deaths = _wait(procs, where, scenario, logs, t0, observe,
                       waiting_for_viewer=logs / "container.log" if live is not None and live.wait else None)
    except BaseException:
        _stop(procs)
        if bag.exists():
            failed = bag.with_name(bag.name + ".failed")
            shutil.rmtree(failed, ignore_errors=True)
            bag.rename(failed)
        raise
    finally:
        if lock is not None:
            lock.close()
    events = sorted(deaths + run_events(bag, read_summaries(logs), wall_t0), key=lambda e: e["t_s"])
    for e in events:
        log(f"event at {e['t_s']:.3f} s: {e['node']}: {e['event']}")
    return GraphRun(bag=bag, logs=logs, domain_id=domain, wall_s=time.monotonic() - t0, events=events,
                    summaries=read_summaries(logs))


CONTAINER = "container"
LIVE_VIEW = "live_view"
LAYOUT_HINT = "ros_ws/src/mr_bringup/config/foxglove_layout.json"


def process_layout(scenario: Scenario, env: dict, live: bool = False) -> dict[str, list[str]]:
    """Which nodes (and the recorder, and the live view) the container hosts, and which run in processes of their
    own."""
    names = [*scenario.nodes, "recorder", *([LIVE_VIEW] if live else [])]
    if scenario.process == "per-node":
        return {CONTAINER: [], "own": names}
    own = [n for n in names if n in scenario.own_process or env.get(f"MRS_PREFIX_{n}")]
    return {CONTAINER: [n for n in names if n not in own], "own": own}


def read_summaries(logs: pathlib.Path) -> dict[str, dict]:
    """Every node's end-of-run figures (``<node>.json``, written by the node on exit)."""
    return {p.stem: json.loads(p.read_text()) for p in sorted(logs.glob("*.json"))}


def run_events(bag: pathlib.Path, summaries: dict[str, dict], wall_t0: float) -> list[dict]:
    """The run events of every node, t_s from the start: those published on ``/mrs/events`` (in the bag: the
    events of a node that was killed) and those in the nodes' summaries (the events of a node the recorder
    could not hear, e.g. across a cut link), each once."""
    events = bag_events(bag, wall_t0)
    seen = {(e["node"], round(e["t_s"], 6), e["event"]) for e in events}
    for node, summary in summaries.items():
        for e in summary.get("events", ()):
            event = {"t_s": e["t_ns"] * 1e-9 - wall_t0, "t_wall_s": e["t_ns"] * 1e-9, "node": node, "kind": e["kind"],
                     "event": e["event"]}
            if (node, round(event["t_s"], 6), e["event"]) not in seen:
                events.append(event)
    return events


def bag_events(bag: pathlib.Path, wall_t0: float) -> list[dict]:
    """The run events the nodes published on ``/mrs/events`` (recorded in the bag), t_s from the start."""
    from rosbags.rosbag2 import Reader

    from mr_analysis.bags import TYPESTORE

    events = []
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topics.EVENTS_TOPIC]
        for conn, _t, raw in reader.messages(connections=conns):
            for status in TYPESTORE.deserialize_cdr(raw, conn.msgtype).status:
                values = {kv.key: kv.value for kv in status.values}
                t_ns = int(values.get("wall_time_ns", 0))
                events.append({"t_s": t_ns * 1e-9 - wall_t0, "t_wall_s": t_ns * 1e-9, "node": status.name,
                               "kind": status.hardware_id, "event": status.message})
    return events


def _wait_serving(proc: subprocess.Popen, log: pathlib.Path, exe: str, timeout: float = 120.0) -> None:
    """A companion (an I/O target the node talks to) is ready once it prints ``<exe>: serving``."""
    deadline = time.monotonic() + timeout
    while f"{exe}: serving" not in log.read_text(errors="replace"):
        if proc.poll() is not None or time.monotonic() > deadline:
            raise GraphError(f"companion '{exe}' did not start serving: {log.read_text(errors='replace')[-500:]}")
        time.sleep(0.05)


def _spawn(exe: pathlib.Path, args: list[str], log: pathlib.Path, env: dict, prefix=()) -> subprocess.Popen:
    """Start ``exe``; ``prefix`` (from ``MRS_PREFIX_<node>``, e.g. ``ip netns exec ns``) wraps the command."""
    return subprocess.Popen([*prefix, str(exe), *args], stdout=open(log, "w"), stderr=subprocess.STDOUT, env=env,
                            start_new_session=True)


def _wait(procs: dict[str, subprocess.Popen], where: dict[str, str], scenario: Scenario, logs: pathlib.Path,
          t0: float, observe=None, waiting_for_viewer: pathlib.Path | None = None) -> list[dict]:
    """Until the pacer finishes; lockstep: any death fails the run; realtime: deaths become events.
    ``waiting_for_viewer``: the log in which the live view says that a viewer subscribed; the run's time budget
    starts only then."""
    pacer = where[next(name for name, spec in scenario.nodes.items() if spec.role == "pacer")]
    recorder = where["recorder"]
    # a hang guard: lockstep runs as fast as its slowest step (the landing strut's numpy step takes ~10 ms)
    budget = 60.0 + (scenario.duration * 20.0 + scenario.steps * 0.02 if scenario.mode == "lockstep"
                     else scenario.duration * 2.0)
    deadline = time.monotonic() + budget
    events: list[dict] = []
    dead: set[str] = set()
    observed = checked = t0
    while procs[pacer].poll() is None:
        if waiting_for_viewer is not None and time.monotonic() - checked >= 0.5:
            checked, deadline = time.monotonic(), time.monotonic() + budget
            if VIEWER_SUBSCRIBED in waiting_for_viewer.read_text(errors="replace"):
                waiting_for_viewer = None
        if observe is not None and time.monotonic() - observed >= 1.0:
            observed = time.monotonic()
            observe({n: p.pid for n, p in procs.items() if p.poll() is None}, observed - t0)
        if scenario.mode == "lockstep":
            try:
                _check_alive(procs, logs, exclude=(pacer,))
            except GraphError as exc:
                raise GraphError(_with_stall_diagnosis(str(exc), procs, scenario, logs)) from None
        else:
            for name, p in procs.items():
                if name not in dead | {pacer, recorder} and p.poll() not in (None, 0):  # 0: a source that ended
                    dead.add(name)
                    how = f"killed by signal {-p.returncode}" if p.returncode < 0 else f"exited with {p.returncode}"
                    events.append({"t_s": time.monotonic() - t0, "node": name, "kind": "death",
                                   "event": f"process {how}"})
        if procs[recorder].poll() not in (None, 0):
            raise GraphError(_failure(recorder, procs[recorder].returncode, logs))
        if time.monotonic() > deadline:
            raise GraphError(f"the run did not finish within {budget:.0f} s; logs in {logs}" + _tls_failures(logs))
        time.sleep(0.05)
    if procs[pacer].returncode != 0:
        message = _failure(pacer, procs[pacer].returncode, logs)
        raise GraphError(_with_stall_diagnosis(message, procs, scenario, logs) if scenario.mode == "lockstep"
                         else message)
    rec = procs[recorder]
    if rec is not procs[pacer]:
        if scenario.mode == "lockstep":
            try:  # the recorder stops itself once it holds every step; if the plant ended early, stop it
                rec.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                rec.send_signal(signal.SIGINT)
        else:  # "the run is over": the recorder finishes once it has worked off its backlog
            rec.send_signal(signal.SIGUSR1)
            try:
                rec.wait(timeout=20.0)
            except subprocess.TimeoutExpired:
                rec.send_signal(signal.SIGINT)
        try:
            rec.wait(timeout=30.0)
        except subprocess.TimeoutExpired:
            raise GraphError(f"the recorder did not complete the bag within 30 s; logs in {logs}") from None
        if rec.returncode != 0:
            raise GraphError(_failure(recorder, rec.returncode, logs))
    _check_alive(procs, logs, exclude=(pacer, recorder, *dead))
    _stop(procs)
    return events


#: What Fast DDS logs when a TCP connection's TLS handshake fails; Fast DDS 2.14 does not retry that connection.
TLS_HANDSHAKE_FAILED = "Handshake failed"


def _tls_failures(logs: pathlib.Path) -> str:
    """The processes whose TLS handshakes failed (so their peers never matched), for a run's error message."""
    failed = sorted(p.stem for p in logs.glob("*.log") if TLS_HANDSHAKE_FAILED in p.read_text(errors="replace"))
    if not failed:
        return ""
    return (f"; a TLS handshake failed in {', '.join(failed)} ({TLS_HANDSHAKE_FAILED} in the log) and Fast DDS "
            "does not retry that connection, so those peers never matched: run again")


def _with_stall_diagnosis(message: str, procs, scenario: Scenario, logs: pathlib.Path) -> str:
    """A lockstep step timed out: name the node that stopped answering, not only the ones that waited.

    Every node writes the inputs it still waits for into its summary on exit; the publisher that is
    waited on but is not itself waiting is where the graph stopped.
    """
    _stop(procs)  # every node exits and writes its summary (a stopped one is killed after the grace period)
    publisher = {t: n for n, spec in scenario.nodes.items() for t in spec.outputs}
    waits = {n: (s["steps"], s["waiting"]) for n, s in read_summaries(logs).items() if s.get("waiting")}
    waited_on = {publisher[t]: t for _, lacks in waits.values() for t in lacks if t in publisher}
    roots = sorted(set(waited_on) - set(waits))
    if not roots:
        return message
    chain = "; ".join(f"'{n}' waited at step {k} for " + ", ".join(f"'{t}' from {publisher.get(t, '?')}"
                                                                  for t in lacks)
                      for n, (k, lacks) in sorted(waits.items()))
    root = ", ".join(f"'{r}' (nothing on '{waited_on[r]}')" for r in roots)
    return f"lockstep run stalled: node {root} stopped answering; {chain}. {message}"


def _check_alive(procs, logs, exclude=()) -> None:
    for name, p in procs.items():
        if name not in exclude and name != "recorder" and p.poll() not in (None, 0):  # 0: finished (a source)
            raise GraphError(_failure(name, p.returncode, logs))


def _failure(name: str, code: int, logs: pathlib.Path) -> str:
    text = (logs / f"{name}.log").read_text(errors="replace").strip().splitlines()
    errors = [line for line in text if "ERROR" in line or line.startswith("error")] or text[-5:]
    how = f"was killed by signal {-code}" if code < 0 else f"exited with code {code}"
    return f"node '{name}' {how}: " + " | ".join(errors[-3:]) + f" (full log: {logs / (name + '.log')})"


def _stop(procs: dict[str, subprocess.Popen]) -> None:
    """SIGINT every node, then the companions (a bridge commands its rig's safe state on the way out)."""
    companions = [n for n in procs if "." in n]
    for group in ([n for n in procs if n not in companions], companions):
        for name in group:
            if procs[name].poll() is None:
                procs[name].send_signal(signal.SIGINT)
        end = time.monotonic() + GRACE_S
        for name in group:
            try:
                procs[name].wait(timeout=max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                print(f"warning: node '{name}' ignored SIGINT; killing it", file=sys.stderr)
                procs[name].kill()
                procs[name].wait()
