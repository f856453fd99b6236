"""Figures of a controller study (thesis Secs. 5.5.2 and 5.6.4), as PNG via matplotlib Agg.

* conflict diagrams: one RMS indicator against another as a controller gain varies, one curve per
  strategy, chosen operating points marked (thesis Figs. 5-9 and 5-14);
* bar charts of the % improvement of each strategy over passive, per indicator and input
  (thesis Figs. 5-10 and 5-15);
* transmissibility curves (thesis Fig. 5-8) and PSD overlays (thesis Fig. 5-13), the latter in the style
  of :mod:`mr_analysis.plot_style`;
* force tracking time histories, the instants that need energy input shaded (thesis Figs. 6-16, 6-17).

Like :mod:`mr_analysis.plots`, figures are :class:`matplotlib.figure.Figure` objects saved through
an Agg canvas at 110 dpi: no pyplot, so no global figure state is left behind.
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from mr_analysis import plot_style
from mr_analysis.plots import _save

#: size of one panel [in]
PANEL = (5.2, 4.0)
#: size of one panel of a frequency plot [in]
FREQUENCY_PANEL = (7.5, 4.5)
IMPROVEMENT_LABEL = "improvement over passive [%]\n(> 0: better than passive)"


@dataclass(frozen=True)
class ConflictPanel:
    """One conflict diagram: ``curves`` = strategy -> (x values, y values, gain values, gain label).

    ``operating_points`` = label -> (x, y); a label equal to a strategy takes that curve's colour.
    """

    curves: Mapping[str, tuple]
    x_label: str
    y_label: str
    title: str = ""
    operating_points: Mapping[str, tuple[float, float]] | None = None


def conflict_diagram(curves: Mapping[str, tuple], path: pathlib.Path, x_label: str, y_label: str, title: str,
                     operating_points: Mapping[str, tuple[float, float]] | None = None) -> pathlib.Path:
    """A single conflict diagram (thesis Fig. 5-9 panel, Fig. 5-14), e.g. RMS acceleration vs RMS working space.

    ``curves`` = strategy label -> ``(x_values, y_values, gain_values, gain_label)``: each strategy
    is a line with markers through its points in gain order, the gain written at both ends as
    ``"<gain_label> = <value>"`` (so ``gain_label`` is a symbol with its unit, e.g. ``"$C_p$ [kNs/m]"``).
    ``operating_points`` = label -> ``(x, y)`` drawn as large stars.
    """
    return conflict_diagrams([ConflictPanel(curves, x_label, y_label, title, operating_points)], path)


def conflict_diagrams(panels: Sequence[ConflictPanel], path: pathlib.Path, ncols: int | None = None,
                      title: str | None = None) -> pathlib.Path:
    """Several conflict diagrams side by side, ``ncols`` per row (default: all in one row).

    E.g. one panel per input (lp10, lp25, white100: thesis Fig. 5-9(a)-(c)), or RMS body
    acceleration and RMS tyre force against RMS working space (thesis Fig. 5-14); with ``ncols`` =
    the number of inputs, a list of acceleration panels then tyre-force panels gives one row each.
    A strategy has the same colour in every panel.
    """
    colors = _colors(label for p in panels for label in (*p.curves, *(p.operating_points or {})))
    fig, axes = _figure(len(panels), ncols or len(panels), title)
    for ax, panel in zip(axes, panels):
        _draw_conflict(ax, panel, colors)
    return _save(fig, path)


def improvement_bars(table: Mapping[str, Mapping[str, Mapping[str, float]]], path: pathlib.Path,
                     title: str, ylabel: str = IMPROVEMENT_LABEL) -> pathlib.Path:
    """% improvement over a reference, passive by default (thesis Figs. 5-10, 5-15, 6-20): one panel per input.

    ``table`` = input label -> {strategy -> {indicator label -> pct}}, pct as from
    :func:`mr_analysis.metrics.improvement_pct` (> 0: lower RMS, i.e. better, than passive).
    Each panel groups the bars by strategy, one bar (and colour) per indicator, values written on
    the bars; a missing entry leaves a gap. Panels share the y axis.
    """
    strategies = list(dict.fromkeys(s for row in table.values() for s in row))
    indicators = list(dict.fromkeys(i for row in table.values() for cell in row.values() for i in cell))
    colors = _colors(indicators)
    width = 0.8 / max(1, len(indicators))
    x = np.arange(len(strategies))
    panel = (max(3.5, 0.9 * len(strategies) * max(1, len(indicators)) / 2 + 1.5), PANEL[1])
    fig, axes = _figure(len(table), len(table), title, panel=panel, sharey=True)
    for ax, (input_label, row) in zip(axes, table.items()):
        for j, indicator in enumerate(indicators):
            values = np.array([row.get(s, {}).get(indicator, np.nan) for s in strategies], dtype=float)
            bars = ax.bar(x + (j - (len(indicators) - 1) / 2) * width, values, width, color=colors[indicator],
                          label=indicator)
            ax.bar_label(bars, labels=[f"{v:.0f}" if np.isfinite(v) else "" for v in values], fontsize=7, padding=1)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xticks(x, strategies, rotation=25, ha="right")
        ax.set_title(input_label)
        ax.grid(axis="y", alpha=0.3)
        ax.margins(y=0.12)
    axes[0].set_ylabel(ylabel)
    axes[0].legend(fontsize=8)
    return _save(fig, path)


def transmissibility_plot(panels: Mapping[str, Mapping[str, tuple]], path: pathlib.Path, title: str | None = None,
                          f_range: tuple[float, float] = (1.0, 50.0)) -> pathlib.Path:
    """Transmissibility curves on log-log axes over ``f_range`` (thesis Fig. 5-8), a dotted line at 1.

    ``panels`` = panel title -> curves, curves = label -> ``(f [Hz], |H|)``, e.g. from
    :func:`mr_analysis.transfer.transmissibility`.  Frequency ticks at 1-2-5 steps.
    """
    fig, axes = _frequency_axes(panels, "transmissibility |H| [-]", title, f_range)
    for ax in axes:
        ax.axhline(1.0, color="0.35", ls=":", lw=0.9)
    return _save(fig, path)


def psd_overlay(panels: Mapping[str, Mapping[str, tuple]], path: pathlib.Path, ylabel: str,
                title: str | None = None, f_range: tuple[float, float] = plot_style.F_RANGE,
                modes: Mapping[str, float] | None = None) -> pathlib.Path:
    """PSDs overlaid on log-log axes over ``f_range`` (thesis Fig. 5-13), as :func:`plot_style.psd_panel`.

    ``panels`` = panel title -> curves, curves = label -> ``(f [Hz], G)``, e.g. from
    :func:`mr_analysis.spectra.psd`; ``ylabel`` names the quantity and its unit, e.g.
    ``"PSD of tyre force [kN$^2$/Hz]"``.  Each panel's y range is set by its own curves; ``modes``
    (name -> frequency [Hz], e.g. :func:`plot_style.quarter_car_modes`) are shaded on every panel.
    """
    fig, axes = _figure(len(panels), 2, title, panel=FREQUENCY_PANEL)
    for ax, (panel_title, curves) in zip(axes, panels.items()):
        plot_style.psd_panel(ax, curves, f_range, modes)
        ax.set(xlabel="frequency [Hz]", ylabel=ylabel, title=panel_title)
        ax.legend(fontsize=8)
    return _save(fig, path)


def force_tracking(panels: Mapping[str, tuple], path: pathlib.Path, title: str | None = None) -> pathlib.Path:
    """Set-point and actual damper force against time (thesis Figs. 6-16, 6-17), one panel per entry.

    ``panels`` = panel title -> ``(t [s], F_d [N], F [N], needs_energy)``, ``needs_energy`` a boolean
    array (e.g. ``F_d v < 0``: the demand is not dissipative); its instants are shaded.
    """
    fig, axes = _figure(len(panels), 1, title, panel=(10.0, 3.6))
    for ax, (panel_title, (t, demand, force, needs_energy)) in zip(axes, panels.items()):
        t, demand, force = (np.asarray(v, dtype=float) for v in (t, demand, force))
        ax.plot(t, demand, lw=1.0, color="k", label="set point $F_d$")
        ax.plot(t, force, lw=1.0, color="C3", label="damper force $F$")
        ax.fill_between(t, 0, 1, where=np.asarray(needs_energy, dtype=bool), transform=ax.get_xaxis_transform(),
                        color="C0", alpha=0.15, lw=0, label="energy input required")
        ax.set(xlabel="time [s]", ylabel="force [N]", title=panel_title)
        ax.set_xlim(t[0], t[-1])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    return _save(fig, path)


def line_panels(panels: Mapping[str, Mapping[str, tuple]], path: pathlib.Path, x_label: str, log_x: bool = False,
                title: str | None = None, ncols: int = 3) -> pathlib.Path:
    """Curves against a common x: one panel per y label, ``panels`` = y label -> {curve label -> (x, y)}; the same
    label keeps its colour in every panel (e.g. a sweep's figures, or time traces of a truth and its estimates)."""
    colors = _colors(label for curves in panels.values() for label in curves)
    fig, axes = _figure(len(panels), ncols, title, panel=(PANEL[0] * 1.15, PANEL[1]))
    for ax, (y_label, curves) in zip(axes, panels.items()):
        for label, (x, y) in curves.items():
            ax.plot(x, y, "-o" if len(np.ravel(x)) < 20 else "-", ms=4, lw=1.2, color=colors[label], label=label)
        if log_x:
            ax.set_xscale("log")
        ax.set(xlabel=x_label, ylabel=y_label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    return _save(fig, path)


def _figure(n: int, ncols: int, title: str | None, panel: tuple[float, float] = PANEL,
            sharey: bool = False) -> tuple[Figure, list[Axes]]:
    """A figure with ``n`` panels of size ``panel`` in rows of ``ncols``, and an optional suptitle."""
    ncols = min(ncols, n)
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(panel[0] * ncols, panel[1] * nrows), layout="constrained")
    axes = list(fig.subplots(nrows, ncols, squeeze=False, sharey=sharey).ravel())
    for ax in axes[n:]:
        fig.delaxes(ax)
    if title:
        fig.suptitle(title)
    return fig, axes[:n]


def _colors(labels: Iterable[str]) -> dict[str, str]:
    """Colours of the default cycle, one per distinct label, in first-seen order."""
    return {label: f"C{i % 10}" for i, label in enumerate(dict.fromkeys(labels))}


def _draw_conflict(ax: Axes, panel: ConflictPanel, colors: Mapping[str, str]) -> None:
    all_x = np.concatenate([np.ravel(c[0]) for c in panel.curves.values()])
    x_mid = 0.5 * (all_x.min() + all_x.max())
    for label, (xs, ys, gains, gain_label) in panel.curves.items():
        xs, ys, gains = (np.asarray(v, dtype=float) for v in (xs, ys, gains))
        ax.plot(xs, ys, "-o", ms=4, lw=1.3, color=colors[label], label=label)
        for end, neighbour in ((0, min(1, xs.size - 1)), (-1, max(-2, -xs.size))):
            _annotate_end(ax, xs, ys, end, neighbour, f"{gain_label} = {gains[end]:g}", colors[label], x_mid)
    for label, (x, y) in (panel.operating_points or {}).items():
        ax.plot(x, y, "*", ms=16, mec="k", mew=0.8, color=colors[label], zorder=5,
                label=None if label in panel.curves else label)
    if panel.operating_points and set(panel.operating_points) & set(panel.curves):
        ax.plot([], [], "*", ms=12, mec="k", mew=0.8, color="0.8", label="operating point")
    ax.set(xlabel=panel.x_label, ylabel=panel.y_label, title=panel.title)
    ax.grid(alpha=0.3)
    ax.margins(0.12)
    ax.legend(fontsize=7.5)


def _annotate_end(ax: Axes, xs: np.ndarray, ys: np.ndarray, end: int, neighbour: int, text: str, color: str,
                  x_mid: float) -> None:
    """Write ``text`` above (below) point ``end`` of a curve if it lies above (below) its ``neighbour``.

    The text runs from the point towards the middle of the panel, ``x_mid``, so it stays inside.
    """
    above = ys[end] >= ys[neighbour]
    ax.annotate(text, (xs[end], ys[end]), xytext=(0, 6 if above else -6), textcoords="offset points", fontsize=7,
                color=color, ha="left" if xs[end] <= x_mid else "right", va="bottom" if above else "top")


def _frequency_axes(panels: Mapping[str, Mapping[str, tuple]], ylabel: str, title: str | None,
                    f_range: tuple[float, float]) -> tuple[Figure, list[Axes]]:
    """One panel per entry of ``panels`` (title -> curves ``label -> (f, values)``), log-log axes."""
    fig, axes = _figure(len(panels), 2, title, panel=FREQUENCY_PANEL)
    for ax, (panel_title, curves) in zip(axes, panels.items()):
        for label, (f, values) in curves.items():
            f, values = np.asarray(f, dtype=float), np.asarray(values, dtype=float)
            sel = (f >= f_range[0]) & (f <= f_range[1])
            ax.plot(f[sel], values[sel], lw=1.1, label=label)
        plot_style.log_frequency_axis(ax, f_range)
        ax.set_yscale("log")
        ax.set(xlabel="frequency [Hz]", ylabel=ylabel, title=panel_title)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    return fig, axes
