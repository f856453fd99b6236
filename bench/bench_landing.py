"""Landing gear benchmarks (issue 16, item 6): the compiled drop and the landing study (the strut: bench_ch4.py).

* ``landing_drop_engine_s``: the worst-case drop (scenario ``landing_i23_mr``: 473 kg at 2.43 m/s, 55 kPa, h = 50 us)
  on the offline engine, ``simulate`` as ``mrs sim`` calls it (blocks built, the compiled loop run to lift-off,
  every history kept), best of 5 once compiled (``landing_drop_first_run_s``: the process's first run, which loads
  or compiles the loop), and ``landing_drop_realtime_factor``, the simulated drop over that time;
* ``study_landing_wall_s``: ``mrs study landing`` as a user runs it (a fresh process: imports, the 37 engine drops
  of the sweeps, the one Radau reference, plots and report), the second of two runs (``study_landing_first_wall_s``:
  the first, which may compile).

Each figure is printed with its target beside it (issue 16): the drop under 0.1 s of engine time (at least 2x real
time), the study under 30 s.  No assertion: the machine's load moves these figures.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time

from bench_common import report

DROP_SCENARIO = "landing_i23_mr"
DROP_TARGET_S, STUDY_TARGET_S = 0.1, 30.0


def _best(fn, repeat: int = 5) -> tuple[float, object]:
    """The least wall time of ``repeat`` calls of ``fn`` and the last result."""
    walls, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
    return min(walls), out


def _study_wall() -> float:
    """Wall time of ``mrs study landing --json`` in a fresh process (the verb's own command line)."""
    with tempfile.TemporaryDirectory(prefix="mrs-bench-landing-") as out:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "mr_bringup.cli", "study", "landing", "--out", out, "--json"],
                       check=True, capture_output=True, text=True)
        return time.perf_counter() - t0


def run(results: dict) -> None:
    from mr_bringup.scenario import load_scenario
    from mr_sim.engine import simulate

    print("landing gear", file=sys.stderr)
    drop = load_scenario(DROP_SCENARIO)
    t0 = time.perf_counter()
    simulate(drop)
    first = time.perf_counter() - t0
    wall, res = _best(lambda: simulate(drop))
    simulated = res.steps * res.h
    results["landing_drop_first_run_s"] = first
    results["landing_drop_realtime_factor"] = simulated / wall
    report(results, "landing_drop_engine_s", wall,
           f"worst-case drop {DROP_SCENARIO} ({res.backend}, {res.steps} steps of {res.h * 1e6:g} us to lift-off "
           f"at {simulated:.3f} s): {wall:.3f} s engine time (best of 5) = {simulated / wall:.1f}x real time; "
           f"target < {DROP_TARGET_S:g} s ({'met' if wall < DROP_TARGET_S else 'MISSED'}); first run in this "
           f"process (loading or compiling the loop): {first:.2f} s")

    walls = [_study_wall() for _ in range(2)]
    results["study_landing_first_wall_s"] = walls[0]
    report(results, "study_landing_wall_s", walls[1],
           f"mrs study landing (fresh process, second run): {walls[1]:.1f} s wall; target < {STUDY_TARGET_S:g} s "
           f"({'met' if walls[1] < STUDY_TARGET_S else 'MISSED'}); first run {walls[0]:.1f} s")

