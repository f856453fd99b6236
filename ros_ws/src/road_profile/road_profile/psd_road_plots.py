"""Plots of :mod:`road_profile.psd_road`, kept apart so the road node never loads matplotlib.

Imported only by the CLI (``mrs road --plot``) and the tests.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from road_profile.psd_road import spatial_psd, spatial_welch


def plot_profile(
    t: np.ndarray,
    displacement: np.ndarray,
    dt: float,
    speed_mps: float,
    C: float,
    w: float,
    band_hz: tuple[float, float],
    path: str | Path,
) -> None:
    """Write a PNG like Fig. 5-12: (a) time history [mm vs s], (b) Welch ``S(psi)`` vs Eq. 5-14."""
    fig = Figure(figsize=(10, 4), layout="constrained")
    FigureCanvasAgg(fig)
    ax_t, ax_s = fig.subplots(1, 2)
    ax_t.plot(t, 1e3 * np.asarray(displacement), lw=0.6)
    ax_t.set(xlabel="time / s", ylabel="road displacement / mm", title="(a) time history")
    f, psi, s = spatial_welch(np.asarray(displacement, dtype=float), dt, speed_mps, band_hz[0])
    shown = (f > 0) & (f <= 2 * band_hz[1])
    ax_s.loglog(psi[shown], s[shown], lw=0.8, label="generated (Welch)")
    psi_band = np.geomspace(band_hz[0], band_hz[1], 50) / speed_mps
    ax_s.loglog(psi_band, spatial_psd(psi_band, C, w), "k--", label=rf"target $C\psi^{{-w}}$, C={C:.3g}, w={w:g}")
    ax_s.set_ylim(bottom=0.1 * spatial_psd(psi_band[-1], C, w))
    ax_s.set(xlabel=r"wave-number $\psi$ / (cycle/m)", ylabel=r"S($\psi$) / (m$^2$/(cycle/m))", title="(b) PSD")
    top = ax_s.secondary_xaxis("top", functions=(lambda p: p * speed_mps, lambda q: q / speed_mps))
    top.set_xlabel(f"frequency / Hz at V = {speed_mps:.1f} m/s")
    ax_s.legend(loc="lower left")
    fig.savefig(path, dpi=120)
