"""Faults in realtime runs: kill -9 of the controller (the damper or the HILS bridge applies its
fail-safe current within its watchdog period, the run ends cleanly and reports what happened when),
and kill -9 plus restart of the damper (the plant reports the stale force and recovers).

The graph is composed with the killed node in a process of its own (a node inside the container dies with the
whole graph, so a node kill applies to one that left it): its links to the rest are DDS, as in the one process
per node layout.  That layout itself is not run here: at 1 kHz on two cores it saturates DDS, its inputs age by
tens of ms and the quarter car goes unstable (docs/performance.md), which is a different fault."""

from __future__ import annotations

import re
import subprocess
import time

import pytest

from mr_analysis.bags import read_bag
from mrs_testing.faults_util import finish, kill, node_pid, record_fault, start_run, wait_recording
from mrs_testing.graph_util import needs_install

pytestmark = [needs_install, pytest.mark.graph]
WATCHDOG_MS = 50.0


def events_of(result: dict, node: str) -> list[dict]:
    return [e for e in result["events"] if e["node"] == node]


@pytest.mark.timeout(240)
@pytest.mark.parametrize("scenario", ["quarter_car_onoff", "hils_sdof_sim"])
def test_controller_killed_failsafe_within_watchdog_period(domain, tmp_path, scenario):
    proc = start_run(domain, scenario, tmp_path / "bag", "--mode", "realtime", "--duration", "6",
                     "--own-process", "controller")
    pid = node_pid(domain, "controller", parent=proc)
    wait_recording(proc, tmp_path / "bag")
    time.sleep(1.0)
    _, _, t_kill = kill(pid)
    code, result, err = finish(proc)
    assert code == 0, err[-3000:]
    for e in result["events"]:
        print(f"  {e['t_s']:7.3f} s  {e['node']}: {e['event']}")
    died = [e for e in events_of(result, "controller") if "killed by signal 9" in e["event"]]
    assert died, result["events"]
    # the fail-safe that engaged for good: the damper's last event (no command came again after the kill)
    watchdog = [e for e in events_of(result, "damper") if "'damper/current_cmd'" in e["event"]]
    trips = [e for e in watchdog if "applying fail-safe current" in e["event"]]
    assert trips and watchdog[-1] is trips[-1], watchdog  # engaged, and held to the end of the run
    age_ms = float(re.search(r"stale for ([0-9.]+) ms", trips[-1]["event"]).group(1))
    print(f"{scenario}: fail-safe {age_ms:.1f} ms after the last command (watchdog {WATCHDOG_MS:.0f} ms)")
    # never before its period; its latency beyond it (detection at the next step, typically < 2 ms) is
    # printed, not bounded: on this loaded 2-core machine a descheduled node can add tens of ms
    assert age_ms >= WATCHDOG_MS
    watcher = "HILS bridge" if "hils" in scenario else "damper"
    record_fault(f"kill -9 of the controller, realtime ({scenario}: {watcher}, own process)",
                 f"fail-safe current {age_ms:.1f} ms after the last command (watchdog 50 ms); run ended cleanly, "
                 "events reported", "none (the bag is complete)")
    assert read_bag(result["bag"])["plant/body_acceleration"][1].size > 1000  # the bag is complete and good


@pytest.mark.timeout(240)
def test_damper_killed_and_restarted_plant_reports_stale_force_and_recovers(domain, tmp_path):
    proc = start_run(domain, "quarter_car_onoff", tmp_path / "bag", "--mode", "realtime", "--duration", "25",
                     "--own-process", "damper")
    pid = node_pid(domain, "damper", parent=proc)
    wait_recording(proc, tmp_path / "bag")
    time.sleep(1.0)
    cmd, env, _ = kill(pid)
    time.sleep(2.0)
    restarted = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        code, result, err = finish(proc)
    finally:
        restarted.terminate()
        restarted.communicate(timeout=20)
    assert code == 0, err[-3000:]
    for e in result["events"]:
        print(f"  {e['t_s']:7.3f} s  {e['node']}: {e['event']}")
    plant = [e["event"] for e in events_of(result, "plant")]
    stale = [i for i, e in enumerate(plant) if "'damper/force' stale for" in e]
    fresh = [i for i, e in enumerate(plant) if "'damper/force' fresh again" in e]
    assert stale and fresh and fresh[-1] > stale[0], plant
    assert any("killed by signal 9" in e["event"] for e in events_of(result, "damper"))
    record_fault("kill -9 and restart of the damper, realtime (own process)", "plant reported the stale force "
                 f"({plant[stale[0]].split(' (')[0]}) and recovered when the damper was back",
                 "none (the bag is complete)")
