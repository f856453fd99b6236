"""Faults of the accelerometer (issue 19): stuck, saturated, dropped out.  The estimator's plausibility checks
detect each within its sample count and report it on ``estimator/sensor_fault``; the controller falls back to its
passive ``fallback_current`` from the next command on, and both nodes report it (run events, ``/diagnostics``).

Offline for every fault and estimator; as a lockstep ROS graph (equal to ``mrs sim``, with the events and the
diagnostics); and the real dropout of a realtime graph: the sensor node stopped (SIGSTOP), its reading gone stale,
which the estimator reports as a dropout."""

from __future__ import annotations

import os
import signal
import time
from dataclasses import replace

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from mr_analysis.bags import TYPESTORE, read_bag
from mr_bringup.scenario import load_scenario
from mr_core.topics import SENSOR_FAULTS
from mr_sim.engine import simulate
from mrs_testing.faults_util import finish, node_pid, record_fault, start_run, wait_recording
from mrs_testing.graph_util import mrs_json, needs_install

SCENARIO = "quarter_car_onoff_kalman"
FALLBACK_A = 0.04  # distinct from the law's 0 and I_max = 0.08 A
ONSET_S = 2.0
#: samples the plausibility check needs (the estimators' defaults: stuck_samples 20, saturation_samples 10)
WITHIN = {"stuck": 20, "saturated": 10, "dropout": 1}
SETS = {"controller": {"fallback_current": FALLBACK_A}, "estimator": {"start_s": 1.0}}  # (start_s: the Kalman's)


def faulted(fault: str, estimator: str = "kalman", duration: float = 4.0):
    sc = load_scenario(SCENARIO, duration=duration)
    sc = replace(sc, nodes={**sc.nodes, "estimator": replace(sc.nodes["estimator"], model=estimator)})
    for node, params in SETS.items():
        if node != "estimator" or estimator == "kalman":
            sc = sc.with_params(node, **params)
    if fault != "none":
        sc = sc.with_params("sensors", accel_fault=fault, accel_fault_at=ONSET_S)
    return sc


def fault_args(fault: str) -> list[str]:
    sets = [f"{n}.{k}={v}" for n, p in SETS.items() for k, v in p.items()]
    sets += [f"sensors.accel_fault={fault}", f"sensors.accel_fault_at={ONSET_S}"]
    return [a for s in sets for a in ("--set", s)]


@pytest.mark.parametrize("estimator", ["kalman", "filtered_integration"])
@pytest.mark.parametrize("fault", ["stuck", "saturated", "dropout"])
def test_each_fault_is_detected_and_the_controller_falls_back(fault, estimator):
    keep = ["estimator/sensor_fault", "damper/current_cmd", "damper/force_demand", "plant/body_acceleration"]
    run = simulate(faulted(fault, estimator), keep=keep)
    healthy = simulate(faulted("none", estimator), keep=keep)
    onset = int(round(ONSET_S / run.h))
    code = run.series["estimator/sensor_fault"]
    detected = int(np.argmax(code > 0))
    assert code[detected] == SENSOR_FAULTS.index(fault)
    assert onset <= detected < onset + WITHIN[fault], (detected, onset)
    assert np.all(code[:detected] == 0.0) and np.all(code[detected:] == code[detected])  # latched
    current = run.series["damper/current_cmd"]
    # the healthy law until the fault begins (then the law on faulty readings until it is seen), the fallback from
    # the command after the detection on (one step of computation delay)
    np.testing.assert_array_equal(current[:onset + 1], healthy.series["damper/current_cmd"][:onset + 1])
    assert np.all(current[detected + 1:] == FALLBACK_A)
    assert np.all(run.series["damper/force_demand"][detected + 1:] == 0.0)
    assert np.all(np.isfinite(run.series["plant/body_acceleration"]))
    assert np.all(healthy.series["estimator/sensor_fault"] == 0.0)  # and no false alarm on the healthy run


def statuses(bag, node: str) -> list:
    out = []
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == "/diagnostics"]
        for conn, _t, raw in reader.messages(connections=conns):
            out += [s for s in TYPESTORE.deserialize_cdr(raw, conn.msgtype).status if s.name.strip("/") == node]
    return out


@needs_install
@pytest.mark.graph
@pytest.mark.timeout(300)
def test_lockstep_graph_reports_the_fault_and_equals_sim(domain, tmp_path):
    args = ["--duration", "4", "--no-plots", *fault_args("stuck")]
    graph = mrs_json(["run", SCENARIO, "--bag", str(tmp_path / "graph"), *args], domain)
    offline = mrs_json(["sim", SCENARIO, "--bag", str(tmp_path / "sim"), *args], domain)
    g, s = read_bag(graph["bag"]), read_bag(offline["bag"])
    for t in ("estimator/sensor_fault", "damper/current_cmd", "sensors/body_imu", "plant/body_acceleration"):
        np.testing.assert_allclose(g[t][1], s[t][1], rtol=0, atol=1e-9 * max(1.0, np.abs(s[t][1]).max()), err_msg=t)
    assert g["estimator/sensor_fault"][1][-1] == SENSOR_FAULTS.index("stuck")
    assert g["damper/current_cmd"][1][-1] == FALLBACK_A
    kinds = {(e["node"], e["kind"]) for e in graph["events"]}
    assert {("estimator", "sensor_fault"), ("controller", "fallback")} <= kinds, graph["events"]
    text = next(e["event"] for e in graph["events"] if e["kind"] == "sensor_fault")
    assert "accelerometer stuck" in text
    estimator, controller = statuses(graph["bag"], "estimator"), statuses(graph["bag"], "controller")
    assert any(st.level == 2 and "accelerometer stuck" in st.message for st in estimator)  # ERROR
    assert any(st.level == 1 and "fallback current 0.04 A" in st.message for st in controller)  # WARN


@needs_install
@pytest.mark.graph
@pytest.mark.timeout(300)
def test_realtime_sensor_dropout_ends_in_the_fallback(domain, tmp_path):
    """The sensor node stops (SIGSTOP) in a realtime run: once the accelerometer's reading is older than
    realtime.stale_s (0.1 s) the estimator reads it as a dead sensor's, reports a dropout, and the controller falls
    back (passive control with the viscous damper: its command goes from 0 to the fallback current); the fault stays
    latched when the sensor comes back.  (The on/off skyhook with the MR damper is not used here: in realtime its
    damper force chatters at the start in some runs, docs/estimation.md.)"""
    bag = tmp_path / "bag"
    sets = [a for n, p in SETS.items() for k, v in p.items() for a in ("--set", f"{n}.{k}={v}")]
    proc = start_run(domain, "quarter_car_passive_kalman", bag, "--mode", "realtime", "--duration", "6",
                     "--own-process", "sensors", *sets)
    pid = node_pid(domain, "sensors", parent=proc)
    wait_recording(proc, bag)
    time.sleep(1.0)
    os.kill(pid, signal.SIGSTOP)
    t_stop = time.time()
    time.sleep(0.5)
    os.kill(pid, signal.SIGCONT)
    code, result, err = finish(proc)
    assert code == 0, err[-3000:]
    events = result["events"]
    fault = [e for e in events if e["node"] == "estimator" and e["kind"] == "sensor_fault"]
    fallback = [e for e in events if e["node"] == "controller" and e["kind"] == "fallback"]
    assert fault and fallback, events
    assert "accelerometer dropout" in fault[0]["event"]
    assert any(e["node"] == "estimator" and e["kind"] == "stale" and "sensors/body_imu" in e["event"] for e in events)
    detected_after = fault[0]["t_wall_s"] - t_stop
    assert detected_after < 0.45, detected_after  # within the stop: stale_s 0.1 s and the 10 ms supervision tick
    data = read_bag(bag)
    assert data["estimator/sensor_fault"][1][-1] == SENSOR_FAULTS.index("dropout")  # latched after SIGCONT
    assert data["damper/current_cmd"][1][-1] == FALLBACK_A
    record_fault("accelerometer dropout: sensor node SIGSTOP 0.5 s, realtime",
                 f"estimator reported a dropout {detected_after * 1e3:.0f} ms after the stop; controller on "
                 f"its fallback current {FALLBACK_A} A, latched", "none (the bag holds the held readings)")
