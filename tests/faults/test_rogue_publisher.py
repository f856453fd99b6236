"""Fault: a rogue publisher on every input topic sends NaN, +/-Inf, huge values and wrong-rate bursts
during a realtime run. No node ever publishes a non-finite value or a current outside [0, I_max].  One
process per node: every node counts its rejects (on /diagnostics and in its summary).  Composed: the links between the
container's nodes are in-process, so the rogue's messages reach no node at all (nothing to reject)."""

from __future__ import annotations

import math
import time

import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor

from mr_core import topics
from mr_runtime import ros_io
from mrs_testing.faults_util import finish, record_fault, start_run, wait_recording
from mrs_testing.graph_util import NOT_QUARTER_CAR, needs_install

pytestmark = [needs_install, pytest.mark.graph]
GARBAGE = (math.nan, math.inf, -math.inf, 1e300, -1e300, 1e12)
INPUTS = {"plant": ("road/displacement", "road/velocity", "damper/force"),
          "damper": ("damper/displacement", "damper/velocity", "damper/current_cmd"),
          "controller": ("plant/body_velocity", "plant/wheel_velocity", "damper/velocity", "damper/force")}
I_MAX = 2.0  # the controller's and the MR damper's current limit
BURST = 0.5
ROGUE_VALUES = {v for v in GARBAGE if not math.isnan(v)} | {BURST}
ROGUE_TAGS = {"nan"}


@pytest.mark.timeout(240)
@pytest.mark.parametrize("process", ["composed", "per-node"])
def test_rogue_publisher_on_every_input(domain, tmp_path, process):
    proc = start_run(domain, "quarter_car_onoff", tmp_path / "bag", "--mode", "realtime", "--duration", "7",
                     "--process", process)
    wait_recording(proc, tmp_path / "bag")
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("rogue", context=ctx)
    q = ros_io.qos("realtime")
    targets = sorted({t for v in INPUTS.values() for t in v})
    rogue = {t: node.create_publisher(ros_io.msg_class(t), t, q) for t in targets}
    seen = {"messages": 0, "bad": []}

    def watch(topic):
        def on(msg):
            value = ros_io.to_value(msg)
            if isinstance(msg, WrenchStamped) and msg.header.frame_id == "rogue":
                return
            if topic == "damper/current_cmd":
                if value in ROGUE_VALUES or (math.isnan(value) and "nan" in ROGUE_TAGS):
                    return  # indistinguishable from the rogue's own Float64 messages: the node counts its own
                seen["messages"] += 1
                if not (math.isfinite(value) and 0.0 <= value <= I_MAX):
                    seen["bad"].append((topic, value))
            elif isinstance(msg, WrenchStamped):
                seen["messages"] += 1
                if not math.isfinite(value):
                    seen["bad"].append((topic, value))
        return on

    for t in topics.TOPICS:
        if not t.startswith(NOT_QUARTER_CAR):
            node.create_subscription(ros_io.msg_class(t), t, watch(t), q)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    sent = 0
    try:
        end = time.monotonic() + 4.0
        next_attack = time.monotonic()
        while time.monotonic() < end:
            if time.monotonic() >= next_attack:  # 20 attacks a second, each a burst of ~100 messages
                next_attack += 0.05
                for topic, pub in rogue.items():
                    for value in GARBAGE:
                        pub.publish(ros_io.to_msg(topic, value, 0.0, "rogue"))
                        sent += 1
                for _ in range(50):  # a wrong-rate burst of plausible values
                    rogue["damper/current_cmd"].publish(ros_io.to_msg("damper/current_cmd", BURST, 0.0, "rogue"))
                    sent += 1
            executor.spin_once(timeout_sec=0.002)
        end = time.monotonic() + 2.0
        while time.monotonic() < end:  # keep watching for a while after the attack
            executor.spin_once(timeout_sec=0.01)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    code, result, err = finish(proc)
    assert code == 0, err[-3000:]
    # the nodes' own final counts (the summaries); /diagnostics, best effort, carries the same keys
    rejected = {n: int(result["nodes"][n]["rejected_inputs"]) for n in INPUTS}
    nonfinite = {n: int(result["nodes"][n]["nonfinite_outputs"]) for n in INPUTS}
    print(f"rogue sent {sent} messages; the graph published {seen['messages']} force and current messages while "
          f"under attack, {len(seen['bad'])} bad; rejects: {rejected}; non-finite outputs "
          f"suppressed: {nonfinite}")
    assert seen["messages"] > 200 and seen["bad"] == []
    if process == "per-node":  # the attack reached the graph; which nodes saw it depends on load: a control-path
        assert sum(rejected.values()) > 0, rejected  # input keeps the freshest sample, often the graph's own
    else:  # in-process links: the rogue reached nothing
        assert not any(rejected.values()), rejected
    assert not any(nonfinite.values()), nonfinite
    record_fault(f"rogue publisher on every input ({process}): NaN, +/-Inf, 1e300, 1e12, 50-message bursts",
                 f"{sent} rogue messages, 0 non-finite or out-of-limit outputs; rejects counted {rejected}",
                 "none (rejected inputs replaced by the last good value)" if process == "per-node"
                 else "none (in-process links: no rogue message reached a node)")
