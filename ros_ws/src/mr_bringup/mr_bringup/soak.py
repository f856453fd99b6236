"""``mrs soak --minutes N``: a realtime graph with the recorder for N minutes of wall time.

Reported (``--json``), from the nodes' own end-of-run summaries (never from log text)::

    {"deadline_miss_rate",          # skipped / due steps of the pacer's wall-clock schedule
     "late", "caught_up", "skipped", "steps_due", "steps",   # the pacer's schedule (DESIGN 4's words)
     "start_lateness_ms": {"p50", "p99", "max"},   # step start minus t0 + k h
     "control_input_age_ms": {"p99", "p999", "max"},   # the oldest input an element held at its steps
     "worst_input_age_ms",          # the same maximum (the key of earlier soaks)
     "applied_command_age_max_ms",  # the oldest current command the damper or bridge applied
     "dropped", "dropped_per_topic",   # published (every publisher's steps run + its initial token) minus
                                       # what the bag holds
     "rss_growth_pct": {PROCESS: pct},  # resident memory from the end of the first fifth to the end
     "step_cpu_us": {NODE: us},     # each node's mean step time (one thread: its CPU per step)
     "cpu_per_step_us",             # CPU of every process of the graph per step (start-up excluded)
     "process", "wall_s", "bag", "events", "per_node": {...}}
"""

from __future__ import annotations

import os
import pathlib
import time

from rosbags.rosbag2 import Reader

from mr_bringup.runner import run_graph
from mr_bringup.scenario import load_scenario
from mr_core import topics


def _rss_kb(pid: int) -> int | None:
    try:
        for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def _cpu_s(pid: int) -> float | None:
    """User + system CPU time [s] of a process (every thread)."""
    try:
        fields = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def soak(minutes: float, scenario_name: str = "quarter_car_onoff", bag: pathlib.Path | None = None,
         log=print, process: str | None = None, live=None) -> dict:
    """``live``: a :class:`mr_bringup.live_view.LiveOptions`, the run served to Foxglove as it goes (``--live``)."""
    duration = minutes * 60.0
    scenario = load_scenario(scenario_name, mode="realtime", duration=duration).with_process(process)
    bag = pathlib.Path(bag or f"runs/soak-{time.strftime('%Y%m%d-%H%M%S')}")
    samples: dict[str, list[tuple[float, int]]] = {}
    cpu: dict[str, list[tuple[float, float]]] = {}

    def observe(pids, elapsed):
        for name, pid in pids.items():
            rss, used = _rss_kb(pid), _cpu_s(pid)
            if rss is not None:
                samples.setdefault(name, []).append((elapsed, rss))
            if used is not None:
                cpu.setdefault(name, []).append((elapsed, used))
        if int(elapsed) % 60 == 0:
            log(f"soak: {elapsed / 60:.1f} of {minutes:g} min")

    run = run_graph(scenario, bag, log=log, observe=observe, live=live)
    counts = _counts(run.bag)
    summaries = run.summaries
    publisher = {topics.absolute(t): name for name, spec in scenario.nodes.items() for t in spec.outputs}
    expected = {t: summaries[n]["steps_run"] + 1 for t, n in publisher.items() if n in summaries}
    dropped = {t: max(0, n - counts.get(t, 0)) for t, n in expected.items()}
    pacer = next(name for name, spec in scenario.nodes.items() if spec.role == "pacer")
    p = summaries.get(pacer, {})
    elements = [s for s in summaries.values() if s.get("role") == "element"]
    ages = {q: max((s["input_age_ms"][q] for s in elements), default=0.0) for q in ("p99", "p999", "max")}
    applied = [float(s["watchdog"]["applied_command_age_max_ms"]) for s in summaries.values() if "watchdog" in s]
    growth = {}
    for name, s in samples.items():
        if len(s) >= 5:
            start = s[len(s) // 5][1]
            growth[name] = 100.0 * (s[-1][1] - start) / start
    return {"deadline_miss_rate": p.get("deadline_miss_rate", 1.0),
            **{k: p.get(k, 0) for k in ("late", "caught_up", "skipped", "steps_due")},
            "steps": p.get("steps_run", 0), "start_lateness_ms": p.get("start_lateness_ms", {}),
            "control_input_age_ms": ages, "worst_input_age_ms": ages["max"],
            "applied_command_age_max_ms": max(applied, default=0.0),
            "dropped": int(sum(dropped.values())), "dropped_per_topic": {t: n for t, n in dropped.items() if n},
            "recorded": int(sum(counts.get(t, 0) for t in expected)),
            "recorded_per_topic": {t: counts.get(t, 0) for t in expected},
            "rss_growth_pct": growth, "rss_mb": {n: s[-1][1] / 1024 for n, s in samples.items()},
            "step_cpu_us": {n: s["step_cpu_us"] for n, s in summaries.items()},
            "cpu_per_step_us": _cpu_per_step(cpu, scenario.h),
            "process": scenario.process, "wall_s": run.wall_s, "bag": str(run.bag), "events": run.events,
            "per_node": {n: {k: s.get(k) for k in ("steps", "steps_run", "rejected_inputs", "step_latency_ms",
                                                   "input_age_ms", "compiled")} for n, s in summaries.items()}}


def _cpu_per_step(cpu: dict[str, list[tuple[float, float]]], h: float) -> float:
    """CPU [us] of every process of the graph per step of h, from the end of the first fifth (start-up
    excluded) to the last sample."""
    total, span = 0.0, 0.0
    for s in cpu.values():
        if len(s) >= 5:
            (ta, ca), (tb, cb) = s[len(s) // 5], s[-1]
            total, span = total + cb - ca, max(span, tb - ta)
    return 1e6 * total / (span / h) if span else float("nan")


def _counts(bag: pathlib.Path) -> dict[str, int]:
    """Message count per topic of a bag."""
    with Reader(bag) as reader:
        return {conn.topic: conn.msgcount for conn in reader.connections}
