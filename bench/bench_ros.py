"""ROS graph benchmarks, each against the middleware measured in the same run.

* ``pingpong_roundtrips_per_s``: an rclpy Float64 ping-pong between two processes (reliable QoS, the
  nodes' EventsExecutor), the baseline the lockstep graph is compared with;
* ``floor_lockstep_steps_per_s``, ``floor_rt_cpu_per_step_us``: the floor probe (bench/floor_probe.py), the
  rclpy cost of the quarter car's topics and subscriptions with trivial callbacks;
* ``lockstep_steps_per_s``: the full quarter-car graph (road, plant, damper, controller, recorder) in
  lockstep, steps per second while stepping, ``lockstep_vs_pingpong`` and ``lockstep_vs_floor``;
* ``rt_p50_ms``, ``rt_p99_ms``, ``rt_max_ms`` (the plant's step latency), ``rt_miss_rate`` (skipped / due
  steps), ``rt_late_rate``, ``rt_skipped``, ``rt_start_lateness_p99_ms``, ``rt_input_age_p999_ms``,
  ``rt_cpu_per_step_us`` and ``rt_cpu_vs_floor``, ``step_cpu_us_<node>``: the realtime 1 kHz quarter-car
  graph for 60 s;
* ``recorder_msgs_per_s``, ``recorder_drops``: what the recorder wrote per second in that run, and what
  it missed.

Every key describes the default, composed process layout; ``per_node_*`` twins the same figures with one
process per node.
"""

from __future__ import annotations

import json
import os
import pathlib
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


def floor(mode: str, seconds: float) -> dict:
    """The floor probe (bench/floor_probe.py) in a process of its own, with the recorder's subscriptions."""
    probe = pathlib.Path(__file__).with_name("floor_probe.py")
    out = subprocess.run([sys.executable, str(probe), mode, str(seconds), "--recorder"], capture_output=True,
                         text=True, timeout=seconds + 120, env=os.environ, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def lockstep_rate(process: str) -> tuple[float, dict]:
    """Steps per second of the lockstep quarter-car graph with the recorder, while stepping (the pacer's own
    figure: its steps over the wall time from its start to its last step)."""
    from mr_bringup.runner import run_graph
    from mr_bringup.scenario import load_scenario

    scenario = load_scenario("quarter_car_onoff", duration=10.0).with_process(process)
    bag = pathlib.Path(tempfile.mkdtemp(prefix="mrs-bench-")) / "lockstep"
    run_ = run_graph(scenario, bag, log=lambda *_: None)
    plant = run_.summaries["plant"]
    return plant["steps"] / plant["run_wall_s"], run_.summaries


def run(results: dict) -> None:
    from mr_bringup.soak import soak

    print("ROS graph", file=sys.stderr)
    os.environ.setdefault("ROS_DOMAIN_ID", str(90 + os.getpid() % 10))
    rtt = pingpong()
    report(results, "pingpong_roundtrips_per_s", 1.0 / rtt,
           f"rclpy ping-pong: median round trip {rtt * 1e3:.3f} ms = {1 / rtt:.0f} round trips/s")
    lock_floor, rt_floor = floor("lockstep", 10.0), floor("realtime", 20.0)
    report(results, "floor_lockstep_steps_per_s", lock_floor["steps_per_s"],
           f"floor probe (12 topics over DDS, trivial callbacks, recorder subscriptions): lockstep "
           f"{lock_floor['steps_per_s']:.0f} steps/s")
    report(results, "floor_rt_cpu_per_step_us", rt_floor["cpu_per_step_us"],
           f"floor probe, realtime 1 kHz: {rt_floor['cpu_per_step_us']:.0f} us CPU per step "
           f"({rt_floor['cpu_pct']:.0f} % of a core, {rt_floor['steps_per_s']:.0f} steps/s)")
    for process, prefix in (("composed", ""), ("per-node", "per_node_")):
        rate, summaries = lockstep_rate(process)
        report(results, f"{prefix}lockstep_steps_per_s", rate, f"lockstep quarter-car graph, {process}: "
               f"{rate:.0f} steps/s")
        report(results, f"{prefix}lockstep_vs_pingpong", rate * rtt, f"  / ping-pong rate = {rate * rtt:.2f}")
        report(results, f"{prefix}lockstep_vs_floor", rate / lock_floor["steps_per_s"],
               f"  / floor probe's lockstep rate = {rate / lock_floor['steps_per_s']:.2f}")
        rt = soak(1.0, bag=pathlib.Path(tempfile.mkdtemp(prefix="mrs-bench-")) / "realtime", log=lambda *_: None,
                  process=process)
        lat = rt["per_node"]["plant"]["step_latency_ms"]
        late = rt["start_lateness_ms"]
        results.update({f"{prefix}rt_p50_ms": lat["p50"], f"{prefix}rt_p99_ms": lat["p99"],
                        f"{prefix}rt_max_ms": lat["max"], f"{prefix}rt_late_rate": rt["late"] / max(rt["steps_due"], 1),
                        f"{prefix}rt_skipped": rt["skipped"], f"{prefix}rt_start_lateness_p99_ms": late.get("p99"),
                        f"{prefix}rt_input_age_p999_ms": rt["control_input_age_ms"]["p999"]})
        report(results, f"{prefix}rt_miss_rate", rt["deadline_miss_rate"],
               f"realtime 1 kHz, 60 s, {process}: skipped {rt['skipped']} of {rt['steps_due']} steps "
               f"({rt['deadline_miss_rate'] * 100:.2f} %), late {rt['late']}, caught up {rt['caught_up']}; start "
               f"lateness p99 {late.get('p99', float('nan')):.3f} ms; control-input age p99.9 "
               f"{rt['control_input_age_ms']['p999']:.2f} ms; plant step p50 {lat['p50']:.3f} p99 {lat['p99']:.3f} ms")
        cpu = rt["cpu_per_step_us"]
        report(results, f"{prefix}rt_cpu_per_step_us", cpu, f"  CPU per step (every process of the graph): "
               f"{cpu:.0f} us = {cpu / rt_floor['cpu_per_step_us']:.2f} x the floor probe's")
        results[f"{prefix}rt_cpu_vs_floor"] = cpu / rt_floor["cpu_per_step_us"]
        for node, us in rt["step_cpu_us"].items():
            report(results, f"{prefix}step_cpu_us_{node}", us, f"  step CPU of {node}: {us:.1f} us")
        per_s = rt["recorded"] / rt["wall_s"]
        results[f"{prefix}recorder_msgs_per_s"] = per_s
        report(results, f"{prefix}recorder_drops", rt["dropped"],
               f"  recorder: {per_s:.0f} messages/s, {rt['dropped']} dropped")
