"""Shared machinery of the studies: gain sweeps as vectorised batches, operating points, tables."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mr_analysis.metrics import improvement_pct
from mr_bringup.progress import Progress
from mr_bringup.scenario import Scenario, load_scenario
from mr_core.block import resolve_params
from mr_sim.engine import simulate


@dataclass(frozen=True)
class Sweep:
    """One strategy's gain sweep: its scenario, the swept parameter and the values."""

    strategy: str
    scenario: str
    node: str
    param: str
    values: tuple[float, ...]
    label: str  # axis / legend name of the gain, e.g. "D_MR [kNs/m]"
    scale: float = 1.0  # display scale of the gain (e.g. 1e-3 for kNs/m)


def param(scenario: Scenario, node: str, name: str):
    """Block parameter ``name`` of ``node`` as ``scenario`` runs it: the given value, else the block default."""
    spec = scenario.nodes[node]
    known = {s.name for s in spec.block_cls.PARAMS}
    if name not in known:
        raise KeyError(f"{scenario.name}: {node} ({spec.model}) has no parameter {name!r}")
    return resolve_params(spec.block_cls.PARAMS, {k: v for k, v in spec.params.items() if k in known},
                          f"{scenario.name}: {node} ({spec.model})")[name]


def same_or_each(values: dict, fmt=str, sep: str = ", ") -> str:
    """``fmt`` of the value when all of ``values`` (e.g. scenario name -> value) agree, else each one with its key."""
    distinct = list(dict.fromkeys(fmt(v) for v in values.values()))
    if len(distinct) == 1:
        return distinct[0]
    return sep.join(f"{fmt(v)} ({k})" for k, v in values.items())


def gain_text(sweep: Sweep, value: float) -> str:
    """A gain of ``sweep`` in its display unit, e.g. "D_MR = 4 kNs/m"."""
    name, unit = _name_unit(sweep)
    return f"{name} = {value * sweep.scale:g}" + (f" {unit}" if unit else "")


def grid_text(sweep: Sweep) -> str:
    """The swept grid of ``sweep`` in its display unit, e.g. "0.5-10 kNs/m (20 values)"."""
    _, unit = _name_unit(sweep)
    lo, hi = min(sweep.values) * sweep.scale, max(sweep.values) * sweep.scale
    return f"{lo:g}-{hi:g}" + (f" {unit}" if unit else "") + f" ({len(sweep.values)} values)"


def _name_unit(sweep: Sweep) -> tuple[str, str]:
    name, _, unit = sweep.label.partition(" [")
    return name, unit.rstrip("]")


def run_sweep(sweep: Sweep, duration: float | None, overrides: dict, progress: Progress | None,
              scenario: Scenario | None = None) -> dict:
    """Metrics arrays over the sweep's values; ``overrides`` = {node: {param: value}}.

    ``scenario`` (default: the sweep's, loaded with ``duration``) is the base being swept.
    """
    scenario = scenario or load_scenario(sweep.scenario, duration=duration)
    for node, params in overrides.items():
        scenario = scenario.with_params(node, **params)
    values = np.asarray(sweep.values, dtype=float)
    res = simulate(scenario, batch={sweep.node: {sweep.param: values}}, keep=None,
                   progress=_ticker(progress))
    return {k: np.atleast_1d(v) for k, v in res.metrics.items()}


def histories(scenario: Scenario, node: str, param: str, values, topics: list[str],
              progress: Progress | None = None) -> dict:
    """Histories of ``topics`` (steps + 1, len(values)) for a batch over ``param``."""
    res = simulate(scenario, batch={node: {param: np.asarray(values, dtype=float)}}, keep=topics,
                   progress=_ticker(progress))
    return {t: np.asarray(v).reshape(res.steps + 1, -1) for t, v in res.series.items()}


def _ticker(progress: Progress | None):
    if progress is None:
        return None
    last = [0]

    def tick(k, steps):
        progress.advance((k - last[0]) / steps)
        last[0] = k
    return tick


def with_improvements(row: dict, reference: dict, pairs: dict[str, str]) -> dict:
    """``row`` plus ``<name>_improvement_pct`` for each name -> metric key (> 0: better)."""
    out = dict(row)
    for name, key in pairs.items():
        out[f"{name}_improvement_pct"] = float(improvement_pct(row[key], reference[key]))
    return out


def pick(metrics: dict, index: int, keys: dict[str, str]) -> dict:
    """The metrics of batch element ``index`` under the study's key names."""
    return {name: float(metrics[key][index]) for name, key in keys.items()}


def markdown_table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        lines.append("| " + " | ".join(f"{c:.3g}" if isinstance(c, float) else str(c) for c in row) + " |")
    return "\n".join(lines)
