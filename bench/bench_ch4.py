"""Ch. 4 strut benchmarks (issue 16, item 6): the strut replay and the identification of the strut parameters.

* ``strut_replay_us_per_step``: :func:`mr_sim.replay.replay` of the strut over the Ch. 4 sine test
  ``ch4_sine_25mm`` (the prototype's MR valve, 2 substeps as the Ch. 4 scenarios run it, h = 100 us), its recorded
  stroke, rate and yield stress from a run of the scenario on the engine; best of 5, per step of one parameter set;
* ``strut_identification_s``: ``mrs identify strut``'s fit (the six parameters Ch. 4 updated and the charge) from
  the bags of the whole Ch. 4 programme (32 tests, ``mr_studies.ch4_programmes``), from the thesis' initial model;
  ``strut_identification_sets``: the parameter sets it simulated.

Printed with the target beside them (identification under 60 s).  No assertion: the machine's load moves these
figures.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench_common import report

REPLAY_SCENARIO = "ch4_sine_25mm"
IDENTIFY_TARGET_S = 60.0


def run(results: dict) -> None:
    from mr_bringup.scenario import load_scenario
    from mr_damper_model.oleo_strut import OleoStrut
    from mr_sim.engine import simulate
    from mr_sim.replay import replay
    from mr_studies import ch4
    from mr_studies.ch4_programmes import programmes

    print("ch4 strut", file=sys.stderr)
    sc = load_scenario(REPLAY_SCENARIO)
    res = simulate(sc)
    inputs = {t: np.ravel(res.series[t]) for t in OleoStrut.INPUTS}
    params = {k: v for k, v in sc.nodes["strut"].params.items() if k != "model"}
    replay(OleoStrut(), params, inputs, res.h)                           # compile or load the loop
    walls = []
    for _ in range(5):
        t0 = time.perf_counter()
        replay(OleoStrut(), params, inputs, res.h)
        walls.append(time.perf_counter() - t0)
    steps = inputs["landing/strut_displacement"].size
    per_step = min(walls) / steps * 1e6
    report(results, "strut_replay_us_per_step", per_step,
           f"strut replay of {REPLAY_SCENARIO}: {per_step:.1f} us per step ({steps} steps of {res.h * 1e6:g} us, MR "
           f"valve, 2 substeps) = {res.h * 1e6 / per_step:.0f}x real time")

    progs = programmes()
    with tempfile.TemporaryDirectory(prefix="mrs-bench-ch4-") as out:
        runs = ch4.record(ch4.run_programmes(progs), Path(out), noise=False, seed=0)
        t0 = time.perf_counter()
        fit = ch4.identify(progs, runs)
        wall = time.perf_counter() - t0
    report(results, "strut_identification_s", wall,
           f"strut identification, 7 parameters from {len(progs)} tests ({fit['n_residuals']} pressure samples): "
           f"{wall:.1f} s (target < {IDENTIFY_TARGET_S:g} s)")
    report(results, "strut_identification_sets", fit["evaluations"],
           f"  {fit['evaluations']} parameter sets simulated, each the whole programme")
