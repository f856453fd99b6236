"""``./mrs bench [--json] [--only offline|solve_ivp|convergence|landing|ch4|ros|live|bags|workflow]``: the benchmarks
of issues 7, 16, 17 (bags, ``mrs sim`` wall time) and 20 (the live view's cost), figures printed as they come.

Every timing is a ratio against a baseline measured in the same run (real time, the middleware's own
ping-pong); the figures are written to ``bench/results.json`` and, with ``--json``, printed as one object.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

import bench_bags  # noqa: E402
import bench_ch4  # noqa: E402
import bench_convergence  # noqa: E402
import bench_landing  # noqa: E402
import bench_live  # noqa: E402
import bench_solve_ivp  # noqa: E402
import bench_workflow  # noqa: E402

import bench_offline  # noqa: E402
import bench_ros  # noqa: E402
from bench_common import save  # noqa: E402

SUITES = {"offline": bench_offline.run, "solve_ivp": bench_solve_ivp.run, "convergence": bench_convergence.run,
          "landing": bench_landing.run, "ch4": bench_ch4.run, "ros": bench_ros.run, "live": bench_live.run,
          "bags": bench_bags.run, "workflow": bench_workflow.run}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="mrs bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    ap.add_argument("--only", choices=tuple(SUITES), action="append", help="run only this suite (repeatable)")
    args = ap.parse_args(argv)
    results: dict = {}
    for name in args.only or SUITES:
        SUITES[name](results)
    save(results)
    if args.json:
        print(json.dumps(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
