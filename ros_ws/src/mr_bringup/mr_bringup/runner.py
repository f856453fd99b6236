"""Run a scenario as a ROS 2 graph: one OS process per node, plus the bag recorder.

The runner writes one params file per node, starts the executables that ``colcon build``
installed (``install/<pkg>/lib/<pkg>/<exe>``, where ``ros2 run`` looks), waits for the plant to
finish (or any node to fail), lets the recorder complete the bag, then stops every node with
SIGINT (SIGKILL after a grace period).  In lockstep a node that dies fails the run (the graph
cannot go on); in realtime it is a fault the graph must survive, as on hardware: the run goes on
(the damper or bridge watchdog applies its fail-safe current), and the node's death and the safety
reactions the nodes log (stale inputs, fail-safe, safe state, recovery) are reported as events.
``MRS_PREFIX_<node>`` in the environment wraps that node's command (``ip netns exec ns``, a container
runtime), e.g. to put the controller on the far side of a network link.  The ROS_DOMAIN_ID comes from
the environment when set,
otherwise a free one is claimed with a lock file; discovery stays on localhost unless
ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise.  A failed run leaves no bag that looks good: the
partial bag is renamed ``<bag>.failed``.
"""

from __future__ import annotations

import fcntl
import os
import pathlib
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

import yaml

from mr_bringup.scenario import NodeSpec, Scenario
from mr_core import topics

GRACE_S = 5.0


class GraphError(RuntimeError):
    """The graph run failed; the message says which node and why."""


#: Log lines of the safety reactions reported as run events (realtime).
EVENT_MARKERS = ("stale for", "fresh again", "fail-safe", "safe state", "EMERGENCY", "recovered")


@dataclass
class GraphRun:
    bag: pathlib.Path
    logs: pathlib.Path
    domain_id: int
    wall_s: float
    events: list[dict] = field(default_factory=list)  # {"t_s", "node", "event"}, t_s from the start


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
        for t in spec.block_cls.OUTPUTS:
            counts[topics.absolute(t)] = int(recording)
    for spec in scenario.nodes.values():
        for t in spec.block_cls.INPUTS:
            counts[topics.absolute(t)] = counts.get(topics.absolute(t), 0) + 1
    sources = sum(spec.role == "source" for spec in scenario.nodes.values())
    # /clock: explicit subscriptions (sources, recorder) + every node's sim-time TimeSource.
    counts[topics.CLOCK_TOPIC] = sources + int(recording) + len(scenario.nodes)
    return counts


def node_parameters(spec: NodeSpec, scenario: Scenario, peers: dict[str, int]) -> dict:
    outputs = [topics.absolute(t) for t in spec.block_cls.OUTPUTS]
    if spec.role == "pacer":
        outputs.append(topics.CLOCK_TOPIC)
    params = {
        "model": spec.model,
        "mode": scenario.mode,
        "h": scenario.h,
        "use_sim_time": scenario.mode == "lockstep",
        "lockstep.peers": [f"{t}={peers[t]}" for t in outputs],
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


def write_params(path: pathlib.Path, node: str, params: dict) -> pathlib.Path:
    path.write_text(yaml.safe_dump({node: {"ros__parameters": params}}, sort_keys=False))
    return path


def run_graph(scenario: Scenario, bag: pathlib.Path, storage: str = "mcap", log=print,
              observe=None) -> GraphRun:
    """Run the scenario's graph and record ``bag``; raise :class:`GraphError` on failure.

    ``observe(pids, elapsed_s)`` is called about once a second while the graph runs, with the pid of
    every node process (e.g. to sample their memory).
    """
    bag = pathlib.Path(bag)
    if bag.exists():
        raise GraphError(f"bag '{bag}' already exists; choose another --bag or remove it")
    bag.parent.mkdir(parents=True, exist_ok=True)
    domain, lock = claim_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    logs = pathlib.Path(tempfile.mkdtemp(prefix=f"mrs-{scenario.name}-"))
    peers = peer_counts(scenario, recording=True)
    procs: dict[str, subprocess.Popen] = {}
    t0 = time.monotonic()
    try:
        rec_params = {"bag": str(bag), "topics": [topics.absolute(t) for t in scenario.topics()],
                      "mode": scenario.mode, "h": scenario.h, "steps": scenario.steps, "storage": storage}
        commands = {"recorder": (executable("mr_bringup", "bag_recorder"), rec_params)}
        for name, spec in scenario.nodes.items():
            commands[name] = (executable(spec.package, spec.executable), node_parameters(spec, scenario, peers))
        pfiles = {name: write_params(logs / f"{name}.params.yaml", name, params)
                  for name, (_, params) in commands.items()}
        for node, (package, exe) in scenario.companions.items():  # e.g. the bridge's UDP rig target
            procs[f"{node}.{exe}"] = _spawn(executable(package, exe), ["--params-file", str(pfiles[node])],
                                            logs / f"{node}.{exe}.log", env)
        for name, (exe, _) in commands.items():
            procs[name] = _spawn(exe, ["--ros-args", "-r", f"__node:={name}", "--params-file", str(pfiles[name])],
                                 logs / f"{name}.log", env, prefix=shlex.split(env.get(f"MRS_PREFIX_{name}", "")))
        log(f"graph '{scenario.name}' started: {len(procs)} processes, ROS_DOMAIN_ID={domain}, logs in {logs}")
        events = _wait(procs, scenario, logs, t0, observe)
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
    if scenario.mode == "realtime":
        events = sorted(events + _logged_events(logs, t0, time.time() - (time.monotonic() - t0)),
                        key=lambda e: e["t_s"])
        for e in events:
            log(f"event at {e['t_s']:.3f} s: {e['node']}: {e['event']}")
    return GraphRun(bag=bag, logs=logs, domain_id=domain, wall_s=time.monotonic() - t0, events=events)


def _spawn(exe: pathlib.Path, args: list[str], log: pathlib.Path, env: dict, prefix=()) -> subprocess.Popen:
    """Start ``exe``; ``prefix`` (from ``MRS_PREFIX_<node>``, e.g. ``ip netns exec ns``) wraps the command."""
    return subprocess.Popen([*prefix, str(exe), *args], stdout=open(log, "w"), stderr=subprocess.STDOUT, env=env,
                            start_new_session=True)


def _wait(procs: dict[str, subprocess.Popen], scenario: Scenario, logs: pathlib.Path, t0: float,
          observe=None) -> list[dict]:
    """Until the pacer finishes; lockstep: any death fails the run; realtime: deaths become events."""
    pacer = next(name for name, spec in scenario.nodes.items() if spec.role == "pacer")
    budget = 60.0 + scenario.duration * (20.0 if scenario.mode == "lockstep" else 2.0)
    deadline = time.monotonic() + budget
    events: list[dict] = []
    dead: set[str] = set()
    observed = t0
    while procs[pacer].poll() is None:
        if observe is not None and time.monotonic() - observed >= 1.0:
            observed = time.monotonic()
            observe({n: p.pid for n, p in procs.items() if p.poll() is None}, observed - t0)
        if scenario.mode == "lockstep":
            try:
                _check_alive(procs, logs, exclude=(pacer,))
            except GraphError as exc:
                raise GraphError(_with_stall_diagnosis(str(exc), logs)) from None
        else:
            for name, p in procs.items():
                if name not in dead | {pacer, "recorder"} and p.poll() not in (None, 0):  # 0: a source that ended
                    dead.add(name)
                    how = f"killed by signal {-p.returncode}" if p.returncode < 0 else f"exited with {p.returncode}"
                    events.append({"t_s": time.monotonic() - t0, "node": name, "event": f"process {how}"})
        if procs["recorder"].poll() not in (None, 0):
            raise GraphError(_failure("recorder", procs["recorder"].returncode, logs))
        if time.monotonic() > deadline:
            raise GraphError(f"the run did not finish within {budget:.0f} s; logs in {logs}")
        time.sleep(0.05)
    if procs[pacer].returncode != 0:
        message = _failure(pacer, procs[pacer].returncode, logs)
        raise GraphError(_with_stall_diagnosis(message, logs) if scenario.mode == "lockstep" else message)
    rec = procs["recorder"]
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
        raise GraphError(_failure("recorder", rec.returncode, logs))
    _check_alive(procs, logs, exclude=(pacer, "recorder", *dead))
    _stop(procs)
    return events


STALL = re.compile(r"\[(\w+)\]: step (\d+) did not complete within ([0-9.]+) s: no message on (.+)$")


def _with_stall_diagnosis(message: str, logs: pathlib.Path) -> str:
    """A lockstep step timed out: name the node that stopped answering, not only the ones that waited.

    Every waiting node logs the topics it lacks and their publishers; the publisher that is waited
    on but is not itself waiting is where the graph stopped.
    """
    time.sleep(1.0)  # the other waiting nodes time out within the same moment
    waits = {}
    for path in logs.glob("*.log"):
        for line in path.read_text(errors="replace").splitlines():
            m = STALL.search(line)
            if m:
                waits[m.group(1)] = (int(m.group(2)), re.findall(r"'([^']+)' from ([\w, ]+)", m.group(4)))
    waited_on = {pub.strip(): topic for _, lacks in waits.values() for topic, pubs in lacks
                 for pub in pubs.split(",") if pub.strip()}
    roots = sorted(set(waited_on) - set(waits))
    if not roots:
        return message
    chain = "; ".join(f"'{n}' waited at step {k} for " + ", ".join(f"'{t}' from {p}" for t, p in lacks)
                      for n, (k, lacks) in sorted(waits.items()))
    root = ", ".join(f"'{r}' (nothing on '{waited_on[r]}')" for r in roots)
    return f"lockstep run stalled: node {root} stopped answering; {chain}. {message}"


def _logged_events(logs: pathlib.Path, t0: float, wall_t0: float) -> list[dict]:
    """The safety reactions the nodes logged (rclpy log lines carry wall-clock stamps)."""
    events = []
    for path in sorted(logs.glob("*.log")):
        for line in path.read_text(errors="replace").splitlines():
            if not any(m in line for m in EVENT_MARKERS) or not line.startswith("["):
                continue
            parts = line.split("] ", 2)  # [LEVEL] [stamp] [node]: text
            try:
                stamp = float(parts[1].lstrip("["))
                text = parts[2].split("]: ", 1)[1]
            except (IndexError, ValueError):
                continue
            events.append({"t_s": stamp - wall_t0, "node": path.stem, "event": text.strip()})
    return events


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
