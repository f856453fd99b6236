"""Across machines: the controller in its own network namespace, joined to the rest of the graph by a
veth pair, so every message crosses a network link on Fast DDS (ROS 2's own DDS, nothing home-made).
A lockstep run equals the single-host result; then the link is cut mid-run in realtime mode and the
damper's fail-safe engages, reported by the run."""

from __future__ import annotations

import os
import re
import subprocess
import time

import pytest

from mrs_testing.faults_util import finish, node_pid, record_fault, start_run, wait_recording
from mrs_testing.graph_util import mrs_json, needs_install

pytestmark = [needs_install, pytest.mark.graph]
TAG = os.getpid() % 10000
NS, HOST_IF, NS_IF = f"mrs{TAG}", f"mrsh{TAG}", f"mrsc{TAG}"
NET = f"10.{200 + TAG % 50}.{TAG % 250}"
UDP_ONLY = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com">
  <transport_descriptors>
    <transport_descriptor><transport_id>udp</transport_id><type>UDPv4</type></transport_descriptor>
  </transport_descriptors>
  <participant profile_name="across_the_link" is_default_profile="true">
    <rtps><userTransports><transport_id>udp</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports></rtps>
  </participant>
</profiles>
"""


def sh(*cmd: str) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True)


def why_not_permitted() -> str | None:
    probe = f"mrsprobe{TAG}"
    r = sh("ip", "netns", "add", probe)
    if r.returncode != 0:
        return f"network namespaces not permitted here: 'ip netns add' says: {r.stderr.strip() or r.returncode}"
    sh("ip", "netns", "del", probe)
    return None


@pytest.fixture(scope="module")
def link(tmp_path_factory):
    reason = why_not_permitted()
    if reason:
        pytest.skip(reason)
    steps = [("ip", "netns", "add", NS),
             ("ip", "link", "add", HOST_IF, "type", "veth", "peer", "name", NS_IF),
             ("ip", "link", "set", NS_IF, "netns", NS),
             ("ip", "addr", "add", f"{NET}.1/24", "dev", HOST_IF), ("ip", "link", "set", HOST_IF, "up"),
             ("ip", "netns", "exec", NS, "ip", "addr", "add", f"{NET}.2/24", "dev", NS_IF),
             ("ip", "netns", "exec", NS, "ip", "link", "set", NS_IF, "up"),
             ("ip", "netns", "exec", NS, "ip", "link", "set", "lo", "up")]
    try:
        for cmd in steps:
            r = sh(*cmd)
            if r.returncode != 0:
                pytest.skip(f"cannot build the veth link ({' '.join(cmd)}): {r.stderr.strip()}")
        profile = tmp_path_factory.mktemp("dds") / "udp_only.xml"
        profile.write_text(UDP_ONLY)
        yield profile
    finally:
        sh("ip", "netns", "del", NS)
        sh("ip", "link", "del", HOST_IF)


@pytest.fixture
def across(link, monkeypatch):
    """Environment of a graph with the controller behind the link (unicast discovery via static peers)."""
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    monkeypatch.setenv("ROS_STATIC_PEERS", f"{NET}.1;{NET}.2")
    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", str(link))  # UDP only: no shared memory shortcut
    monkeypatch.setenv("MRS_PREFIX_controller", f"ip netns exec {NS}")


@pytest.mark.timeout(300)
def test_lockstep_across_the_link_equals_single_host(domain, tmp_path, across):
    args = ["--duration", "4", "--no-plots"]
    proc = start_run(domain, "quarter_car_onoff", tmp_path / "run", *args)
    pid = node_pid(domain, "controller", parent=proc)
    netns = os.readlink(f"/proc/{pid}/ns/net") != os.readlink("/proc/self/ns/net")
    code, result, err = finish(proc)
    assert code == 0, err[-3000:]
    single = mrs_json(["sim", "quarter_car_onoff", *args, "--bag", str(tmp_path / "sim")], domain)
    print(f"controller in its own network namespace: {netns}\nacross the link: {result['metrics']}\n"
          f"single host:     {single['metrics']}")
    assert netns
    for key, value in single["metrics"].items():
        assert result["metrics"][key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
    record_fault("controller in another network namespace (veth link), lockstep", "metrics equal the single-host "
                 "run to 1e-9", "none")


@pytest.mark.timeout(300)
def test_link_cut_in_realtime_engages_failsafe(domain, tmp_path, across):
    proc = start_run(domain, "quarter_car_onoff", tmp_path / "bag", "--mode", "realtime", "--duration", "7")
    wait_recording(proc, tmp_path / "bag")
    time.sleep(1.5)
    assert sh("ip", "link", "set", HOST_IF, "down").returncode == 0
    t_cut = time.monotonic()
    code, result, err = finish(proc)
    sh("ip", "link", "set", HOST_IF, "up")
    assert code == 0, err[-3000:]
    for e in result["events"]:
        print(f"  {e['t_s']:7.3f} s  {e['node']}: {e['event']}")
    late = [e for e in result["events"] if e["node"] == "damper" and "applying fail-safe" in e["event"]]
    assert late, "the damper never applied its fail-safe current after the link was cut"
    age_ms = float(re.search(r"stale for ([0-9.]+) ms", late[-1]["event"]).group(1))
    print(f"link cut {time.monotonic() - t_cut:.1f} s before the end; fail-safe {age_ms:.1f} ms after the last command")
    assert age_ms >= 50.0  # never before the watchdog period; the latency beyond it is printed
    watchdog = [e for e in result["events"] if e["node"] == "damper" and "'damper/current_cmd'" in e["event"]]
    assert watchdog[-1] is late[-1]  # engaged, and held to the end of the run: the link stayed down
    record_fault("network link to the controller cut mid-run, realtime", f"damper fail-safe {age_ms:.1f} ms after the "
                 "last command, held to the end; reported as events", "none on the plant's side of the link")
    assert any(e["node"] == "controller" and "stale" in e["event"] for e in result["events"])
