"""Plots of :mod:`mr_damper_model.sine_response`, kept apart so the damper node never loads matplotlib.

Imported only by the CLI (``mrs damper-fv --plot``) and the tests.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


def plot_loops(resp: Mapping[str, np.ndarray], path, title: str = "") -> None:
    """Write a PNG with the force/velocity (kN vs m/s) and force/displacement (kN vs mm) loops."""
    fig = Figure(figsize=(10.0, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax_v, ax_x = fig.subplots(1, 2)
    f_kn = resp["F"] * 1e-3
    for ax, data, label in ((ax_v, resp["v"], "velocity (m/s)"), (ax_x, resp["x"] * 1e3, "displacement (mm)")):
        ax.plot(data, f_kn, lw=1.2)
        ax.set_xlabel(label)
        ax.set_ylabel("force (kN)")
        ax.grid(True, alpha=0.4)
    ax_v.set_title("force / velocity")
    ax_x.set_title("force / displacement")
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)
