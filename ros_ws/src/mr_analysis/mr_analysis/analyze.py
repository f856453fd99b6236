"""``mrs analyze``: metrics, spectra and plots of a recorded bag (optionally against a reference)."""

from __future__ import annotations

import pathlib

import numpy as np

from mr_analysis import plots as plots_mod
from mr_analysis.bags import read_bag
from mr_analysis.landing import landing_metrics
from mr_sim.metrics import metrics_from_series


def bag_metrics(data: dict, h: float, skip_s: float) -> dict:
    return metrics_from_series({t: v for t, (_, v) in data.items()}, h, skip_s)


def analyze_bag(bag: pathlib.Path, skip_s: float = 2.0, reference: str | None = None, plots: bool = True) -> dict:
    """Metrics of ``bag``; PNGs ``<bag>.timeseries.png`` and ``<bag>.psd.png`` beside it."""
    bag = pathlib.Path(bag)
    data = read_bag(bag)
    if "landing/strut_force" in data:
        t = data["landing/strut_force"][0]
        h = float(np.median(np.diff(t)))
        return {"metrics": landing_metrics({k: v for k, (_, v) in data.items()}, h),
                "steps": len(data["landing/strut_displacement"][0]) - 1, "bag": str(bag)}
    if "plant/body_acceleration" not in data:
        raise ValueError(f"bag '{bag}' has neither plant/body_acceleration nor landing/strut_force: "
                         "not a suspension or landing run")
    h = plots_mod.series_step(data)
    result = {"metrics": bag_metrics(data, h, skip_s), "steps": len(data["plant/body_acceleration"][0]) - 1,
              "bag": str(bag)}
    runs = {bag.name: data}
    if reference:
        ref = read_bag(pathlib.Path(reference))
        ref_metrics = bag_metrics(ref, plots_mod.series_step(ref), skip_s)
        result["reference_metrics"] = ref_metrics
        result["change_pct"] = {k: 100.0 * (v - ref_metrics[k]) / ref_metrics[k]
                                for k, v in result["metrics"].items() if ref_metrics.get(k)}
        runs = {f"reference: {pathlib.Path(reference).name}": ref, **runs}
    if plots:
        base = bag.parent / bag.name
        result["plots"] = [
            str(plots_mod.time_histories(runs, base.with_name(bag.name + ".timeseries.png"))),
            str(plots_mod.spectra(runs, h, base.with_name(bag.name + ".psd.png"), skip_s)),
        ]
    return result

