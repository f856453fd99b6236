"""ROS graph benchmarks, each against the middleware measured in the same run.

* ``pingpong_roundtrips_per_s``: an rclpy Float64 ping-pong between two processes (reliable QoS, the
  nodes' EventsExecutor), the baseline the lockstep graph is compared with;
* ``lockstep_steps_per_s``: the full quarter-car graph (road, plant, damper, controller, recorder) in
  lockstep, steps per second while stepping, and ``lockstep_vs_pingpong``;
* ``rt_p50_ms``, ``rt_p99_ms``, ``rt_max_ms``, ``rt_miss_rate``: the realtime 1 kHz quarter-car graph for
  60 s (the plant's step latency, tick to published, and its missed ticks);
* ``recorder_msgs_per_s``, ``recorder_drops``: what the recorder wrote per second in that run, and what
  it missed.
"""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

from bench_common import report

ECHO = """
import rclpy, sys
from rclpy.experimental import EventsExecutor
from std_msgs.msg import Float64
rclpy.init()
node = rclpy.create_node("pong")
pub = node.create_publisher(Float64, "pong", 10)
node.create_subscription(Float64, "ping", lambda m: pub.publish(m), 10)
ex = EventsExecutor(); ex.add_node(node)
print("ready", flush=True)
try:
    while rclpy.ok():
        ex.spin_once(timeout_sec=0.5)
except Exception:  # SIGTERM from the benchmark: done
    pass
"""
STAMP = re.compile(r"^\[\w+\] \[([0-9.]+)\]")


def pingpong(n: int = 3000) -> float:
    """Median round trip [s] of a Float64 between two processes."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from std_msgs.msg import Float64

    echo = subprocess.Popen([sys.executable, "-c", ECHO], stdout=subprocess.PIPE, text=True, env=os.environ)
    echo.stdout.readline()
    rclpy.init()
    node = rclpy.create_node("ping")
    got = []
    pub = node.create_publisher(Float64, "ping", 10)
    node.create_subscription(Float64, "pong", lambda m: got.append(time.perf_counter()), 10)
    ex = EventsExecutor()
    ex.add_node(node)
    try:
        while pub.get_subscription_count() < 1 or node.count_publishers("pong") < 1:
            ex.spin_once(timeout_sec=0.05)
        time.sleep(0.5)
        rtt = []
        for i in range(n + 200):
            got.clear()
            t0 = time.perf_counter()
            pub.publish(Float64(data=float(i)))
            while not got:
                ex.spin_once(timeout_sec=0.1)
            if i >= 200:  # warm-up
                rtt.append(got[0] - t0)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        echo.terminate()
        echo.wait()
    return float(np.median(rtt))


def _stamp(log: pathlib.Path, text: str) -> float:
    for line in log.read_text().splitlines():
        if text in line:
            return float(STAMP.match(line).group(1))
    raise RuntimeError(f"'{text}' not in {log}")


def run(results: dict) -> None:
    from mr_bringup.runner import run_graph
    from mr_bringup.scenario import load_scenario
    from mr_bringup.soak import soak

    print("ROS graph", file=sys.stderr)
    os.environ.setdefault("ROS_DOMAIN_ID", str(90 + os.getpid() % 10))
    rtt = pingpong()
    report(results, "pingpong_roundtrips_per_s", 1.0 / rtt,
           f"rclpy ping-pong: median round trip {rtt * 1e3:.3f} ms = {1 / rtt:.0f} round trips/s")
    scenario = load_scenario("quarter_car_onoff", duration=10.0)
    bag = pathlib.Path(tempfile.mkdtemp(prefix="mrs-bench-")) / "lockstep"
    run_ = run_graph(scenario, bag, log=lambda *_: None)
    plant = run_.logs / "plant.log"
    stepping = _stamp(plant, "finished after") - _stamp(plant, "all peers matched")
    rate = scenario.steps / stepping
    report(results, "lockstep_steps_per_s", rate, f"lockstep quarter-car graph: {rate:.0f} steps/s "
           f"({scenario.steps} steps in {stepping:.1f} s)")
    report(results, "lockstep_vs_pingpong", rate * rtt, f"lockstep / ping-pong rate = {rate * rtt:.2f}")
    rt = soak(1.0, bag=bag.with_name("realtime"), log=lambda *_: None)
    lat = rt["plant_step_latency_ms"]
    results.update({"rt_p50_ms": lat["p50"], "rt_p99_ms": lat["p99"], "rt_max_ms": lat["max"]})
    report(results, "rt_miss_rate", rt["deadline_miss_rate"], f"realtime 1 kHz, 60 s: plant step latency p50 "
           f"{lat['p50']:.3f} p99 {lat['p99']:.3f} max {lat['max']:.2f} ms; missed ticks "
           f"{rt['deadline_miss_rate'] * 100:.2f} %")
    per_s = rt["recorded"] / rt["wall_s"]
    results["recorder_msgs_per_s"] = per_s
    report(results, "recorder_drops", rt["dropped"], f"recorder: {per_s:.0f} messages/s, {rt['dropped']} dropped")
