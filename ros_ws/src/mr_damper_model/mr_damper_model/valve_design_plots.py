"""The Fig. 3-13 sweep plot of :mod:`mr_damper_model.valve_design`, kept apart so no node loads matplotlib.

Imported only by the CLI (``mrs valve-size --plot``) and the tests.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mr_damper_model.magnetic_circuit import B_SATURATION, CURRENT_LIMIT, CURRENT_RATING, Candidates, sweep
from mr_damper_model.valve_design import RE_CRITICAL, design, preset

_PANELS = (  # (title, y label, value from Candidates)
    ("(a) flux density in the steel", "B_s (T)", lambda c: c.circuit.b_steel),
    ("(b) control ratio", "lambda (-)", lambda c: c.control_ratio),
    ("(c) current", "I (A)", lambda c: c.circuit.current),
    ("(d) time constant", "tau (ms)", lambda c: c.circuit.time_constant * 1e3),
    ("(e) Reynolds number", "Re (-)", lambda c: c.reynolds),
    ("(f) maximum pressure drop", "dP_max (MPa)", lambda c: c.pressure_drop * 1e-6),
)


def plot_design_sweep(name: str, path) -> Path:
    """Write the six panels of thesis Fig. 3-13 for preset ``name`` to the PNG ``path``; return the path.

    B_s, lambda, I, tau, Re and dP_max at (Q_max, tau_y_max) against the wrap number, for one
    stage and the chosen stage number, at the start gap (dashed) and the tuned gap (solid).  The
    chosen design is starred; dotted lines mark 1.3 T, 2.5 A and the accepted 2.625 A, Re_c = 1000
    and the desired dP_max.
    """
    p, best = preset(name), design(name)
    fig = Figure(figsize=(13.0, 7.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 3).ravel()
    n_best, w_best, h_best = int(best.geometry.stages), int(best.geometry.wraps), float(best.geometry.gap)
    stages = sorted({1, n_best})
    for gap, style in sorted({(p.gap0, "--"), (h_best, "-")}):
        _plot_gap(axes, sweep(p.packaging, p.fluid, p.flow_rate, gap, stages, p.wraps), stages, gap, style)
    limits = ((B_SATURATION,), (), (CURRENT_RATING, CURRENT_LIMIT), (), (RE_CRITICAL,), (p.dp_max * 1e-6,))
    for ax, (title, label, value), lines in zip(axes, _PANELS, limits):
        for level in lines:
            ax.axhline(level, color="k", ls=":", lw=1.0)
        ax.plot(w_best, value(best), "k*", ms=12)
        ax.set(title=title, xlabel="wrap number", ylabel=label)
        ax.grid(True, alpha=0.4)
    axes[1].legend(fontsize=8)
    fig.suptitle(f"{p.description}: Q = {p.flow_rate:.4g} m^3/s, tau_y = {p.fluid.tau_y_max * 1e-3:.0f} kPa; "
                 f"chosen n = {n_best} stage(s) x {w_best} wraps, h = {h_best * 1e3:.2f} mm")
    fig.savefig(path, dpi=110)
    return Path(path)


def _plot_gap(axes: np.ndarray, candidates: Candidates, stages: list[int], gap: float, style: str) -> None:
    """Draw one gap's sweep, a line per stage number, on the six panels."""
    for colour, n in zip(("tab:blue", "tab:red"), stages):
        sel = candidates.geometry.stages == n
        for ax, (_, _, value) in zip(axes, _PANELS):
            ax.plot(candidates.geometry.wraps[sel], value(candidates)[sel], style, marker="o", ms=3, color=colour,
                    label=f"{n} stage{'s' if n > 1 else ''}, h = {gap * 1e3:.2f} mm")
