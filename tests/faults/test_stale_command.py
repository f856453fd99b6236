"""Fault: the controller paused (SIGSTOP) for longer than the damper's watchdog period in a realtime run.  The
damper applies the fail-safe, then the next fresh command, never a queued one: no command older than the
period is ever applied (the damper's own account, in its summary and in the bag's /diagnostics; commands
are aged from their source's stamp, and control-path subscriptions keep the freshest sample only).  The graph
is composed with the controller in its own process, so the command reaches the damper over DDS (why not one
process per node: tests/faults/test_node_death_realtime.py)."""

from __future__ import annotations

import os
import re
import signal
import time

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from mr_analysis.bags import TYPESTORE
from mrs_testing.faults_util import finish, node_pid, record_fault, start_run, wait_recording
from mrs_testing.graph_util import needs_install

pytestmark = [needs_install, pytest.mark.graph]
WATCHDOG_MS = 50.0
PAUSE_S = 0.5


def damper_diagnostics(bag) -> list[dict]:
    out = []
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == "/diagnostics"]
        for conn, _t, raw in reader.messages(connections=conns):
            for status in TYPESTORE.deserialize_cdr(raw, conn.msgtype).status:
                if status.name.strip("/") == "damper":
                    out.append({kv.key: kv.value for kv in status.values})
    return out


def command_times(bag) -> np.ndarray:
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == "/damper/current_cmd"]
        return np.array([t for _, t, _ in reader.messages(connections=conns)]) * 1e-9


@pytest.mark.timeout(240)
def test_paused_controller_no_stale_command_applied(domain, tmp_path):
    proc = start_run(domain, "quarter_car_onoff", tmp_path / "bag", "--mode", "realtime", "--duration", "7",
                     "--own-process", "controller")
    pid = node_pid(domain, "controller", parent=proc)
    wait_recording(proc, tmp_path / "bag")
    time.sleep(1.0)
    os.kill(pid, signal.SIGSTOP)
    t_stop = time.time()
    time.sleep(PAUSE_S)
    os.kill(pid, signal.SIGCONT)
    t_cont = time.time()
    code, result, err = finish(proc)
    assert code == 0, err[-3000:]
    events = [e for e in result["events"] if e["node"] == "damper" and "'damper/current_cmd'" in e["event"]]
    for e in events:
        print(f"  {e['t_s']:7.3f} s  {e['kind']}: {e['event']}")
    # the fail-safe was engaged when the controller resumed (a busy machine may add short trips elsewhere, and
    # the one the pause caused may have begun just before it), and commands came again after it
    before = [e for e in events if e["t_wall_s"] <= t_cont]
    restored = [e for e in events if e["kind"] == "recovered" and e["t_wall_s"] >= t_cont]
    assert before and before[-1]["kind"] == "failsafe" and restored, events
    assert float(re.search(r"stale for ([0-9.]+) ms", before[-1]["event"]).group(1)) >= WATCHDOG_MS
    restored_age = float(re.search(r"command ([0-9.]+) ms old", restored[0]["event"]).group(1))
    assert restored_age <= WATCHDOG_MS  # the command that ended the fail-safe was fresh
    applied_ms = float(result["nodes"]["damper"]["watchdog"]["applied_command_age_max_ms"])
    in_bag = max(float(d["applied_command_age_max_ms"]) for d in damper_diagnostics(result["bag"]))
    print(f"oldest command applied {applied_ms:.2f} ms (bag diagnostics {in_bag:.2f} ms); restored by a "
          f"{restored_age:.1f} ms old command")
    assert in_bag <= applied_ms <= WATCHDOG_MS
    # no burst: after the pause the commands come at the loop's rate, not as a replayed backlog
    t = command_times(result["bag"])
    after = t[(t > t_cont) & (t < t_cont + 1.0)]
    burst = max(np.sum((after >= a) & (after < a + 0.01)) for a in after) if after.size else 0
    # printed, not bounded: the recorder stamps a command when it takes it, so its own stalls bunch stamps too
    print(f"commands in the second after the pause: {after.size}; most in any 10 ms: {burst}")
    assert after.size > 0  # commands came again
    assert t_cont - t_stop >= PAUSE_S
    record_fault(f"SIGSTOP of the controller for {PAUSE_S * 1e3:.0f} ms, realtime (controller in its own process)",
                 f"fail-safe, then a {restored_age:.1f} ms old command; no applied command older than "
                 f"{applied_ms:.1f} ms (watchdog {WATCHDOG_MS:.0f} ms); at most {burst} commands in 10 ms after",
                 "none (the bag is complete)")
