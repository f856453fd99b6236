"""Helpers of the fault tests: start a graph run in the background, find and kill its node processes."""

from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
import time


def start_run(domain: int, scenario: str, bag: pathlib.Path, *args: str) -> subprocess.Popen:
    from mrs_testing.graph_util import isolated_env  # (rclpy: not needed to print the table)

    return subprocess.Popen([sys.executable, "-m", "mr_bringup.cli", "run", scenario, "--bag", str(bag),
                             "--no-plots", "--json", *args], env=isolated_env(domain), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def node_pid(domain: int, node: str, timeout: float = 60.0, parent: subprocess.Popen | None = None) -> int:
    """The pid of the process running ``node`` in ``domain`` (waits for it to appear); with ``parent`` (the
    ``mrs run`` process) only its own children count, never a process of an earlier run in the same domain."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        out = subprocess.run(["pgrep", "-f", f"__node:={node} "], capture_output=True, text=True).stdout.split()
        for pid in map(int, out):
            try:
                env = pathlib.Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
                ppid = int(pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError):
                continue
            if f"ROS_DOMAIN_ID={domain}".encode() in env and (parent is None or ppid == parent.pid):
                return pid
        time.sleep(0.1)
    raise AssertionError(f"no process for node '{node}' in domain {domain}")


def kill(pid: int, sig: int = signal.SIGKILL) -> tuple[list[str], dict, float]:
    """Kill ``pid``; return its command line, environment and the kill time (monotonic)."""
    cmd = [a.decode() for a in pathlib.Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0") if a]
    env = dict(e.decode().split("=", 1) for e in pathlib.Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
               if b"=" in e)
    os.kill(pid, sig)
    return cmd, env, time.monotonic()


def finish(proc: subprocess.Popen, timeout: float = 180.0) -> tuple[int, dict | None, str]:
    out, err = proc.communicate(timeout=timeout)
    try:
        result = json.loads(out) if out.strip() else None
    except json.JSONDecodeError:
        result = None
    return proc.returncode, result, err


def wait_recording(proc: subprocess.Popen, bag: pathlib.Path, size: int = 200_000, timeout: float = 90.0) -> None:
    """Until the run's bag holds ``size`` bytes: the graph is up and stepping."""
    deadline = time.monotonic() + timeout
    while not (bag / f"{bag.name}.mcap").exists() or (bag / f"{bag.name}.mcap").stat().st_size < size:
        assert time.monotonic() < deadline and proc.poll() is None, "the run never got going"
        time.sleep(0.1)


RESULTS = pathlib.Path(os.environ.get("MRS_ROOT", ".")) / "runs" / "reliability.jsonl"


def record_fault(fault: str, survived: str, data_lost: str) -> None:
    """Append one row of the reliability table (docs/reliability.md) from a fault test's own measurements."""
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    with RESULTS.open("a") as fh:
        fh.write(json.dumps({"fault": fault, "survived": survived, "data_lost": data_lost,
                             "when": time.strftime("%Y-%m-%d %H:%M")}) + "\n")


def table(path: pathlib.Path = RESULTS) -> str:
    """The newest row per fault as a markdown table: ``python tests/mrs_testing/faults_util.py``."""
    rows = {}
    for line in path.read_text().splitlines():
        row = json.loads(line)
        rows[row["fault"]] = row
    out = ["| fault injected | survived | data lost | measured |", "|---|---|---|---|"]
    out += [f"| {r['fault']} | {r['survived']} | {r['data_lost']} | {r['when']} |" for r in rows.values()]
    return "\n".join(out)


if __name__ == "__main__":
    print(table())
