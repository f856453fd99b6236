"""The floor probe: the quarter-car graph's topics and subscriptions in one process, trivial callbacks.

Four rclpy nodes (road, plant, damper, controller) and, with ``--recorder``, a fifth subscribing
raw to every data topic, on one EventsExecutor, over Fast DDS, with the graph's 12 topics (13 with
``/clock`` in lockstep) and 22 subscriptions of the contract (plus the recorder's), messages built
once and reused, no numpy: the rclpy cost of this topology, below which no design that sends
every signal over DDS can go.  The graph container goes below it by delivering in-process
(``mr_runtime.intra_process``); ``bench_ros`` reports both.

* lockstep: synchronous dataflow as fast as it goes (the plant publishes step k when it holds
  the road's and the damper's k-th messages, the road answers ``/clock``, the damper and the
  controller fire on their inputs) -> steps per second;
* realtime: the plant and the road publish on the host's wall-clock loop at 1 kHz, the damper
  and the controller answer on arrival -> CPU per step (every thread of the process).

    python bench/floor_probe.py lockstep|realtime SECONDS [--recorder]   # prints one JSON object
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.experimental import EventsExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

WRENCH = {"plant/tyre_force", "damper/force", "damper/force_demand"}
GRAPH = {  # node: (outputs, inputs); the first input of an element is its trigger
    "road": (["road/displacement", "road/velocity"], []),
    "plant": (["plant/body_velocity", "plant/wheel_velocity", "damper/displacement", "damper/velocity",
               "plant/body_acceleration", "plant/suspension_travel", "plant/tyre_force"],
              ["road/displacement", "road/velocity", "damper/force"]),
    "damper": (["damper/force"], ["damper/displacement", "damper/velocity", "damper/current_cmd"]),
    "controller": (["damper/current_cmd", "damper/force_demand"],
                   ["plant/body_velocity", "plant/wheel_velocity", "damper/velocity", "damper/force"]),
}


def probe(mode: str, seconds: float, recorder: bool) -> dict:
    rclpy.init()
    depth = HistoryPolicy.KEEP_ALL if mode == "lockstep" else HistoryPolicy.KEEP_LAST
    qos = QoSProfile(history=depth, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    ex = EventsExecutor()
    nodes, pubs, counts = {}, {}, {}

    def fire(name):
        for pub, msg in pubs[name]:
            pub.publish(msg)

    def on_input(name, topic):
        ins = GRAPH[name][1]
        if mode == "realtime":
            return (lambda m: fire(name)) if topic == ins[0] and name != "plant" else (lambda m: None)

        def cb(m):  # lockstep: fire once every input has one more message
            c = counts[name]
            c[topic] += 1
            if all(c[t] > c["fired"] for t in ins):
                c["fired"] += 1
                fire(name)
                if name == "plant":
                    clock_pub.publish(clock_msg)
        return cb

    for name, (outs, ins) in GRAPH.items():
        node = rclpy.create_node(name)
        nodes[name] = node
        ex.add_node(node)
        pubs[name] = [(node.create_publisher(WrenchStamped if t in WRENCH else Float64, t, qos),
                       WrenchStamped() if t in WRENCH else Float64()) for t in outs]
        counts[name] = dict.fromkeys(ins, 0) | {"fired": 0}
        for t in ins:
            node.create_subscription(WrenchStamped if t in WRENCH else Float64, t, on_input(name, t), qos)
    clock_pub = nodes["plant"].create_publisher(Clock, "/clock", qos)
    clock_msg = Clock()
    if mode == "lockstep":
        nodes["road"].create_subscription(Clock, "/clock", lambda m: fire("road"), qos)
    received = [0]
    if recorder:
        rec = rclpy.create_node("recorder")
        ex.add_node(rec)
        for t in [t for outs, _ in GRAPH.values() for t in outs]:
            rec.create_subscription(WrenchStamped if t in WRENCH else Float64, t,
                                    lambda raw: received.__setitem__(0, received[0] + 1), qos, raw=True)
    end = time.monotonic() + 2.0
    while time.monotonic() < end:  # discovery
        ex.spin_once(timeout_sec=0.01)
    c0, t0 = time.process_time(), time.monotonic()
    if mode == "lockstep":
        fire("road"), fire("damper"), fire("controller"), fire("plant")  # initial tokens
        clock_pub.publish(clock_msg)
        while time.monotonic() - t0 < seconds:
            ex.spin_once(timeout_sec=0.1)
        steps = counts["plant"]["fired"]
    else:
        h, steps = 1e-3, 0
        while time.monotonic() - t0 < seconds:
            due = t0 + steps * h
            wait = due - time.monotonic()
            if wait > 0:
                ex.spin_once(timeout_sec=wait)
                continue
            fire("road")
            fire("plant")
            steps += 1
    wall, cpu = time.monotonic() - t0, time.process_time() - c0
    for node in nodes.values():
        node.destroy_node()
    rclpy.shutdown()
    return {"mode": mode, "steps": steps, "wall_s": wall, "steps_per_s": steps / wall,
            "cpu_per_step_us": cpu / max(steps, 1) * 1e6, "cpu_pct": 100.0 * cpu / wall,
            "recorder_received": received[0]}


if __name__ == "__main__":
    print(json.dumps(probe(sys.argv[1], float(sys.argv[2]), "--recorder" in sys.argv)))
