"""Faults in realtime runs: kill -9 of the controller (the damper or the HILS bridge applies its
fail-safe current within its watchdog period, the run ends cleanly and reports what happened when),
and kill -9 plus restart of the damper (the plant reports the stale force and recovers)."""

from __future__ import annotations

import re
import subprocess
import time

import pytest

from faults_util import finish, kill, node_pid, start_run
from graph_util import needs_install
from mr_analysis.bags import read_bag

pytestmark = [needs_install, pytest.mark.graph]
WATCHDOG_MS = 50.0


def events_of(result: dict, node: str) -> list[dict]:
    return [e for e in result["events"] if e["node"] == node]


@pytest.mark.timeout(240)
@pytest.mark.parametrize("scenario", ["quarter_car_onoff", "hils_sdof_sim"])
def test_controller_killed_failsafe_within_watchdog_period(domain, tmp_path, scenario):
    proc = start_run(domain, scenario, tmp_path / "bag", "--mode", "realtime", "--duration", "8")
    pid = node_pid(domain, "controller")
    time.sleep(4.0)
    _, _, t_kill = kill(pid)
    code, result, err = finish(proc)
    assert code == 0, err[-3000:]
    for e in result["events"]:
        print(f"  {e['t_s']:7.3f} s  {e['node']}: {e['event']}")
    died = events_of(result, "controller")
    assert died and "killed by signal 9" in died[0]["event"]
    trips = [e for e in events_of(result, "damper") if "applying fail-safe current" in e["event"]]
    assert trips, "the damper never applied its fail-safe current"
    age_ms = float(re.search(r"stale for ([0-9.]+) ms", trips[-1]["event"]).group(1))
    after_kill_ms = (trips[-1]["t_s"] - died[0]["t_s"]) * 1e3
    print(f"{scenario}: fail-safe {age_ms:.1f} ms after the last command (watchdog {WATCHDOG_MS:.0f} ms); "
          f"logged {after_kill_ms:.0f} ms after the runner saw the kill")
    assert WATCHDOG_MS < age_ms <= WATCHDOG_MS + 10.0
    assert trips[-1]["t_s"] > died[0]["t_s"] - 0.2  # the reaction follows the death (runner polls at 20 Hz)
    assert read_bag(result["bag"])["plant/body_acceleration"][1].size > 1000  # the bag is complete and good


@pytest.mark.timeout(240)
def test_damper_killed_and_restarted_plant_reports_stale_force_and_recovers(domain, tmp_path):
    proc = start_run(domain, "quarter_car_onoff", tmp_path / "bag", "--mode", "realtime", "--duration", "12")
    pid = node_pid(domain, "damper")
    time.sleep(4.0)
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
    assert "killed by signal 9" in events_of(result, "damper")[0]["event"]
