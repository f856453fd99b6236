"""The HILS bridge is a drop-in for the damper node, and its UDP path over
loopback gives the in-process sim backend's result, surviving dropped and corrupted packets."""

from __future__ import annotations

import copy
import socket
import subprocess
import sys

import numpy as np
import pytest
import yaml

from hils_bridge.backends import UdpBackend
from hils_bridge.chain import HilsBridge
from mr_bringup.scenario import find_scenario_dir, load_scenario, scenario_names
from mrs_testing.faults_util import record_fault
from mrs_testing.graph_util import mrs_json, needs_install
from mrs_testing.hils_util import LossyLink, drive, free_port

BRIDGE = "hils_bridge/hils_bridge_node"


def scenario_doc(name: str) -> dict:
    return yaml.safe_load((find_scenario_dir() / f"{name}.yaml").read_text())


def test_every_mr_damper_scenario_takes_the_bridge_with_one_line(tmp_path):
    """Swapping mr_damper_node for hils_bridge_node needs no other change (every shipped scenario)."""
    swapped = []
    for name in scenario_names():
        doc = scenario_doc(name)
        model = (doc.get("damper") or {}).get("ros__parameters", {}).get("model", "mr_dynamic")
        if "damper" not in doc or model not in ("mr_dynamic", "viscous"):
            continue  # no damper, or an ideal force actuator (no specimen a displacement rig can test)
        doc["graph"].setdefault("nodes", {})["damper"] = BRIDGE
        path = tmp_path / f"{name}.yaml"
        path.write_text(yaml.safe_dump(doc))
        sc = load_scenario(str(path))
        assert (sc.nodes["damper"].package, sc.nodes["damper"].executable) == tuple(BRIDGE.split("/"))
        assert sc.nodes["damper"].kind.lifecycle
        swapped.append(name)
    print("swapped:", swapped)
    assert len(swapped) >= 8


@pytest.mark.parametrize("family", ["hils_sdof", "hils_quarter_car"])
def test_hils_scenarios_are_their_damper_node_twin_but_for_the_damper_lines(family):
    model, sim, udp = (scenario_doc(f"{family}_{n}") for n in ("model", "sim", "udp"))

    def strip(doc):
        doc = copy.deepcopy(doc)
        doc["graph"].pop("description")
        doc["graph"].pop("nodes", None)
        doc["graph"].pop("companions", None)
        for key in ("backend", "udp.bind", "udp.peer"):
            doc["damper"]["ros__parameters"].pop(key, None)
        return doc

    assert sim["graph"]["nodes"] == {"damper": BRIDGE} and "backend" not in sim["damper"]["ros__parameters"]
    assert udp["graph"]["companions"] == {"damper": "hils_bridge/udp_rig_sim"}
    assert udp["damper"]["ros__parameters"]["backend"] == "udp"
    assert strip(sim) == strip(model) == strip(udp)


@needs_install
@pytest.mark.graph
@pytest.mark.timeout(300)
def test_swapped_graph_runs_and_equals_the_engine(domain, tmp_path):
    doc = scenario_doc("sdof_onoff_skyhook")
    doc["graph"].setdefault("nodes", {})["damper"] = BRIDGE
    path = tmp_path / "sdof_onoff_hils.yaml"
    path.write_text(yaml.safe_dump(doc))
    args = ["--duration", "4", "--no-plots"]  # metrics skip the first 2 s
    graph = mrs_json(["run", str(path), *args, "--bag", str(tmp_path / "run")], domain)
    engine = mrs_json(["sim", str(path), *args, "--bag", str(tmp_path / "sim")], domain)
    damper_node = mrs_json(["sim", "sdof_onoff_skyhook", *args, "--bag", str(tmp_path / "model")], domain)
    print("bridge graph:", graph["metrics"], "\ndamper node:", damper_node["metrics"])
    for key, value in engine["metrics"].items():
        assert graph["metrics"][key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
    assert graph["metrics"]["rms_body_acc"] != pytest.approx(damper_node["metrics"]["rms_body_acc"], rel=1e-3)


@needs_install
@pytest.mark.graph
@pytest.mark.timeout(300)
def test_quarter_car_hils_sim_runs_as_a_graph_and_equals_the_engine(domain, tmp_path):
    """The Sec. 6.4 HILS simulation (bridge, simulated rig, Carrera specimen) as a ROS graph."""
    args = ["--duration", "3", "--no-plots"]  # metrics skip the first 2 s
    graph = mrs_json(["run", "hils_quarter_car_sim", *args, "--bag", str(tmp_path / "run")], domain)
    engine = mrs_json(["sim", "hils_quarter_car_sim", *args, "--bag", str(tmp_path / "sim")], domain)
    print("bridge graph:", graph["metrics"])
    for key, value in engine["metrics"].items():
        assert graph["metrics"][key] == pytest.approx(value, rel=1e-9, abs=1e-12), key


@needs_install
@pytest.mark.graph
@pytest.mark.timeout(300)
@pytest.mark.parametrize("family", ["hils_sdof", "hils_quarter_car"])
def test_udp_graph_equals_in_process_sim_backend_within_noise(domain, tmp_path, family):
    doc = scenario_doc(f"{family}_udp")
    bridge, target = free_port(), free_port()
    doc["damper"]["ros__parameters"].update({"udp.bind": f"127.0.0.1:{bridge}", "udp.peer": f"127.0.0.1:{target}",
                                             "rig.noise_n": 20.0})
    path = tmp_path / "udp.yaml"
    path.write_text(yaml.safe_dump(doc))
    args = ["--duration", "4", "--no-plots"]  # metrics skip the first 2 s
    udp = mrs_json(["run", str(path), *args, "--bag", str(tmp_path / "udp")], domain)
    sim = mrs_json(["sim", str(path), *args, "--bag", str(tmp_path / "sim")], domain)  # engine: the sim backend
    quiet = mrs_json(["sim", f"{family}_sim", *args, "--bag", str(tmp_path / "quiet")], domain)
    print("udp graph:", udp["metrics"], "\nsim backend:", sim["metrics"], "\nno load-cell noise:", quiet["metrics"])
    for key, value in sim["metrics"].items():  # same seeded load-cell noise: equal to round-off
        assert udp["metrics"][key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
    assert udp["metrics"]["rms_body_acc"] == pytest.approx(quiet["metrics"]["rms_body_acc"], rel=0.05)
    assert udp["metrics"]["rms_body_acc"] != quiet["metrics"]["rms_body_acc"]


@pytest.mark.timeout(120)
def test_udp_packet_loss_and_corruption_detected_counted_survived():
    """Dropped, corrupted, duplicated and foreign packets are counted; the forces equal the sim backend's."""
    target = ("127.0.0.1", free_port())
    faults = {("demand", 30): "drop", ("measurement", 60): "drop", ("measurement", 90): "corrupt",
              ("demand", 120): "corrupt", ("measurement", 150): "duplicate"}
    link = LossyLink(target, faults)
    bridge_addr = f"127.0.0.1:{free_port()}"
    rig = subprocess.Popen([sys.executable, "-m", "hils_bridge.udp_rig_sim", "--bind", f"{target[0]}:{target[1]}",
                            "--peer", f"127.0.0.1:{link.to_target.getsockname()[1]}", "--h", "0.001",
                            "--mode", "lockstep"], stderr=subprocess.PIPE, text=True)
    assert "serving" in rig.stderr.readline()
    udp = UdpBackend(bridge_addr, f"127.0.0.1:{link.to_bridge.getsockname()[1]}", timeout_s=0.1, retries=3)
    udp.open()
    stray = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        block = HilsBridge()
        block.attach(udp)
        block.reset({}, 1)
        stray.sendto(b"not a packet from the peer", udp.bind)
        forces = drive(block)
        health = udp.health()
    finally:
        stray.close()
        udp.close()
        link.close()
        rig.terminate()
        target_log = rig.communicate(timeout=10)[1]
    reference = HilsBridge()
    reference.reset({}, 1)
    np.testing.assert_array_equal(forces, drive(reference))  # survived: bit-identical to the sim backend
    print("bridge:", {k: v for k, v in health.items() if k.startswith("udp.")}, "\ntarget:", target_log.strip())
    # each lost or rejected packet costs one timeout and one retransmission of the demand (a loaded machine
    # may add a late answer: one more timeout, and the late answer is then counted stale)
    timeouts = int(health["udp.timeouts"])
    assert timeouts >= 4 and int(health["udp.retransmits"]) == timeouts
    assert int(health["udp.stale"]) >= 1 + (timeouts - 4)
    assert int(health["udp.rejected_crc"]) == 1 and int(health["udp.foreign"]) == 1
    assert '"rejected_crc": 1' in target_log
    answered = int(target_log.split('"retransmits_answered": ')[1].split(",")[0])
    assert answered >= 2  # the lost and the corrupted answer, resent from the cache
    record_fault("UDP to the rig: a dropped demand, a dropped and a corrupted answer, a corrupted demand, a duplicate, "
                 "a foreign datagram", f"detected and counted ({timeouts} timeouts, 1 CRC reject, 1 foreign); forces "
                 "bit-identical to the in-process rig", "none")
    assert '"steps": 300' in target_log  # a retransmitted demand is answered from the cache, never stepped twice
