"""Offline engine benchmarks: one configuration against real time, and a 1000-configuration sweep.

* ``realtime_factor_single``: simulated seconds per wall second of one quarter car with the dynamic
  MR damper under on/off skyhook on the 60 s motorway (``quarter_car_onoff``), compiled loop loaded
  (``first_run_s``: the first run of the process, which loads or compiles it), and
  ``realtime_factor_single_numpy`` with the numpy loop;
* ``sweep_1000_wall_s``: the same 60 s run for 1000 configurations as one vectorised batch (on/off
  I_max over 0-0.5 A), with ``sweep_config_s_per_s`` and the sweep's peak resident memory
  (``sweep_peak_rss_mb``, measured in a fresh process), and that memory at a tenth and ten times the
  batch and a sixth of the duration, to show it scales with the batch, not the duration (metrics are
  streamed).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np

from bench_common import report

DURATION = 60.0


def _sweep(n: int, duration: float) -> dict:
    """Run the sweep in this process; the figures as a dict (used by the child process)."""
    from mr_bringup.scenario import load_scenario
    from mr_sim.engine import simulate

    scenario = load_scenario("quarter_car_onoff", duration=duration)
    before = _peak_rss_mb()
    t0 = time.perf_counter()
    res = simulate(scenario, batch={"controller": {"I_max": np.linspace(0.0, 0.5, n)}}, keep=None)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "peak_rss_mb": _peak_rss_mb(), "import_rss_mb": before,
            "rms_body_acc_mean": float(np.mean(res.metrics["rms_body_acc"]))}


def _peak_rss_mb() -> float:
    """This process's peak resident memory (VmHWM; unlike getrusage's ru_maxrss it is not inherited across exec)."""
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmHWM in /proc/self/status")


def _child(n: int, duration: float) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", str(n), str(duration)], capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout)


def run(results: dict) -> None:
    from mr_bringup.scenario import load_scenario
    from mr_sim.engine import simulate

    print("offline engine", file=sys.stderr)
    scenario = load_scenario("quarter_car_onoff", duration=DURATION)
    t0 = time.perf_counter()
    simulate(scenario, keep=None)
    first = time.perf_counter() - t0
    walls = []
    for _ in range(5):
        t0 = time.perf_counter()
        res = simulate(scenario, keep=None)
        walls.append(time.perf_counter() - t0)
    wall = min(walls)
    report(results, "realtime_factor_single", DURATION / wall,
           f"one configuration ({res.backend}): {DURATION:.0f} s simulated in {wall:.3f} s (best of 5) = "
           f"{DURATION / wall:.0f}x "
           f"real time (first run in this process, loading or compiling the loop: {first:.2f} s)")
    results["first_run_s"] = first
    t0 = time.perf_counter()
    simulate(scenario, keep=None, backend="numpy")
    numpy_wall = time.perf_counter() - t0
    report(results, "realtime_factor_single_numpy", DURATION / numpy_wall,
           f"the same with the numpy loop: {numpy_wall:.2f} s = {DURATION / numpy_wall:.1f}x real time")
    sweep = _child(1000, DURATION)
    report(results, "sweep_1000_wall_s", sweep["wall_s"], f"1000 configurations x {DURATION:.0f} s: "
           f"{sweep['wall_s']:.1f} s wall, {1000 * DURATION / sweep['wall_s']:.0f} configuration-seconds per second")
    results["sweep_config_s_per_s"] = 1000 * DURATION / sweep["wall_s"]
    report(results, "sweep_peak_rss_mb", sweep["peak_rss_mb"], f"peak resident memory {sweep['peak_rss_mb']:.0f} MB "
           f"(the process after imports: {sweep['import_rss_mb']:.0f} MB)")
    runs = {"100x60s": _child(100, DURATION), "1000x10s": _child(1000, DURATION / 6), "1000x60s": sweep,
            "10000x10s": _child(10000, DURATION / 6)}
    mb = {key: run_["peak_rss_mb"] for key, run_ in runs.items()}
    results["sweep_rss_scaling_mb"] = mb
    report(results, "sweep_rss_1000x10s_mb", mb["1000x10s"], "peak memory: " + ", ".join(
        f"{key.replace('x', ' x ')} {value:.1f} MB" for key, value in mb.items())
        + f" (imports alone {sweep['import_rss_mb']:.1f} MB): it scales with the batch, not the duration")

if __name__ == "__main__" and sys.argv[1:2] == ["--child"]:
    print(json.dumps(_sweep(int(sys.argv[2]), float(sys.argv[3]))))
