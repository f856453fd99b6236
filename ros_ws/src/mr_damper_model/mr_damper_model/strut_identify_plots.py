"""Figure of ``mrs identify strut --plot``: measured against fitted chamber pressures, test by test."""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


def plot_fit(tests: Sequence, fitted: Mapping[str, float], start: Mapping[str, float],
             path: str | pathlib.Path) -> pathlib.Path:
    """One panel per test: measured P_2 and P_1 (bar) against time, with the start and the fitted model's."""
    from mr_damper_model.strut_identify_tool import simulate

    cols = min(4, len(tests))
    rows = math.ceil(len(tests) / cols)
    fig = Figure(figsize=(4.0 * cols, 2.8 * rows), constrained_layout=True)
    FigureCanvasAgg(fig)
    for k, test in enumerate(tests):
        ax = fig.add_subplot(rows, cols, k + 1)
        t = test.h * np.arange(test.stroke.size)
        sims = simulate(test, [dict(start), dict(fitted)])
        for measured, key, colour in ((test.pressure_fluid, "fluid", "C0"), (test.pressure_gas, "gas", "C1")):
            label = "P_2" if key == "fluid" else "P_1"
            ax.plot(t, measured / 1e5, ".", ms=1.5, color=colour, label=f"{label} measured")
            ax.plot(t, sims[key][:, 0] / 1e5, ":", lw=1.0, color=colour, label=f"{label} start")
            ax.plot(t, sims[key][:, 1] / 1e5, "-", lw=1.0, color="k" if key == "fluid" else "0.4",
                    label=f"{label} fitted")
        ax.set_title(test.name, fontsize=8)
        ax.set_xlabel("t (s)", fontsize=8)
        ax.set_ylabel("pressure (bar)", fontsize=8)
        ax.tick_params(labelsize=7)
        if k == 0:
            ax.legend(fontsize=6)
    path = pathlib.Path(path)
    fig.savefig(path, dpi=110)
    return path
