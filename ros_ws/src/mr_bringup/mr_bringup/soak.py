"""``mrs soak --minutes N``: the realtime quarter-car graph with the recorder, for N minutes of wall time.

Reported (``--json``)::

    {"deadline_miss_rate",        # the plant's missed 1 kHz ticks / its steps
     "worst_input_age_ms",        # the oldest input any node held, over the /diagnostics samples after the
                                  # first fifth (nodes start one by one: start-up is not staleness)
     "dropped",                   # messages published but not in the bag (every data topic)
     "rss_growth_pct": {NODE: pct},  # resident memory from the end of the first fifth to the end
     "steps", "wall_s", "bag", "per_node": {...}}

Each node publishes one message per topic per step plus its initial token, and logs its step count on
exit, so every data topic should reach the bag ``steps + 1`` times: what is missing was dropped.
A missed deadline is a tick of the plant's 1 kHz wall-clock schedule that did not run in time.
"""

from __future__ import annotations

import pathlib
import re
import time

from rosbags.rosbag2 import Reader

from mr_analysis.bags import TYPESTORE
from mr_bringup.runner import run_graph
from mr_bringup.scenario import load_scenario
from mr_core import topics

EXIT = re.compile(r"exit after (\d+) steps \((\d+) deadline misses\); step latency p50 ([0-9.]+) "
                  r"p99 ([0-9.]+) max ([0-9.]+) ms")


def _rss_kb(pid: int) -> int | None:
    try:
        for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def soak(minutes: float, scenario_name: str = "quarter_car_onoff", bag: pathlib.Path | None = None,
         log=print) -> dict:
    duration = minutes * 60.0
    scenario = load_scenario(scenario_name, mode="realtime", duration=duration)
    bag = pathlib.Path(bag or f"runs/soak-{time.strftime('%Y%m%d-%H%M%S')}")
    samples: dict[str, list[tuple[float, int]]] = {}

    def observe(pids, elapsed):
        for name, pid in pids.items():
            rss = _rss_kb(pid)
            if rss is not None:
                samples.setdefault(name, []).append((elapsed, rss))
        if int(elapsed) % 60 == 0:
            log(f"soak: {elapsed / 60:.1f} of {minutes:g} min")

    run = run_graph(scenario, bag, log=log, observe=observe)
    counts, diags = _read(run.bag)
    exits = {}  # node -> (steps, deadline misses), as each node logged on exit
    for path in run.logs.glob("*.log"):
        m = EXIT.search(path.read_text(errors="replace"))
        if m:
            exits[path.stem] = (int(m.group(1)), int(m.group(2)), *map(float, m.groups()[2:]))
    publisher = {topics.absolute(t): name for name, spec in scenario.nodes.items() for t in spec.block_cls.OUTPUTS}
    expected = {t: exits[n][0] + 1 for t, n in publisher.items() if n in exits}  # one per step + the initial token
    dropped = {t: max(0, n - counts.get(t, 0)) for t, n in expected.items()}
    pacer = next(name for name, spec in scenario.nodes.items() if spec.role == "pacer")
    steps, misses, *latency = exits.get(pacer, (0, 0, 0.0, 0.0, 0.0))
    ages = [float(v) for node in diags.values() for d in node[len(node) // 5:]  # after the start-up fifth
            for k, v in d.items() if k.startswith("input_age_ms.")]
    growth = {}
    for name, s in samples.items():
        if len(s) >= 5 and name != "recorder":
            start = s[len(s) // 5][1]
            growth[name] = 100.0 * (s[-1][1] - start) / start
    return {"deadline_miss_rate": misses / max(steps + misses, 1), "worst_input_age_ms": max(ages, default=0.0),
            "dropped": int(sum(dropped.values())), "rss_growth_pct": growth, "steps": steps,
            "deadline_misses": misses, "wall_s": run.wall_s,
            "plant_step_latency_ms": dict(zip(("p50", "p99", "max"), latency)),
            "recorded": int(sum(counts.values())), "recorded_per_topic": {t: counts.get(t, 0)
                                                                                 for t in expected},
            "dropped_per_topic": {t: n for t, n in dropped.items() if n}, "bag": str(run.bag), "events": run.events,
            "per_node": {n: {"steps": exits.get(n, (None,))[0], **{k: d[-1].get(k) for k in (
                "rejected_inputs", "step_latency_p50_ms", "step_latency_max_ms")}} for n, d in diags.items()},
            "rss_mb": {n: s[-1][1] / 1024 for n, s in samples.items()}}


def _read(bag: pathlib.Path) -> tuple[dict[str, int], dict[str, list[dict]]]:
    """Message counts per topic and every node's /diagnostics key/values, in time order."""
    counts: dict[str, int] = {}
    diags: dict[str, list[dict]] = {}
    with Reader(bag) as reader:
        for conn in reader.connections:
            counts[conn.topic] = conn.msgcount
        diag = [c for c in reader.connections if c.topic == topics.DIAGNOSTICS_TOPIC]
        for conn, _t, raw in reader.messages(connections=diag):
            for status in TYPESTORE.deserialize_cdr(raw, conn.msgtype).status:
                diags.setdefault(status.name.strip("/"), []).append({kv.key: kv.value for kv in status.values})
    return counts, diags
