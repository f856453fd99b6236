"""The Fig. 6-5 plot of :mod:`hils_bridge.identification`, kept apart so the bridge never loads matplotlib.

Imported only by ``mrs identify-actuator --plot`` (:mod:`hils_bridge.identify_tool`) and the tests.  The figure
is an object-oriented Agg figure: no pyplot state, no global backend switch, nothing left open afterwards.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hils_bridge.identification import HALF_POWER, FrequencyResponse

__all__ = ["plot_frequency_response"]


def plot_frequency_response(fr: FrequencyResponse, path, title: str = "Actuator frequency response (thesis Fig. 6-5)",
                            reference: FrequencyResponse | None = None) -> None:
    """Two stacked axes like thesis Fig. 6-5, saved as PNG (dpi 120).

    (a) magnitude ``|x_actual / x_demand|`` (linear, 0-1.5) with the -3 dB level and the bandwidth marked;
    (b) unwrapped phase in degrees with the pure-delay line ``-360 f dt`` for the identified ``dt``. Both against
    frequency (0 to the highest analysed bin), with the delay-estimation band shaded and an optional ``reference``
    response (e.g. :func:`~hils_bridge.identification.model_frequency_response`) drawn as a second line.
    """
    fmax = float(fr.f_hz[-1])
    lo, hi = fr.band_hz
    fig = Figure(figsize=(7.0, 6.5))
    FigureCanvasAgg(fig)
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    try:
        for ax in (ax_m, ax_p):
            ax.axvspan(lo, hi, color="0.9", zorder=0, label=f"delay band {lo:g}-{hi:g} Hz")
            ax.grid(True, alpha=0.4)

        ax_m.plot(fr.f_hz, fr.magnitude, color="C0", label="identified (H1)")
        ax_m.axhline(HALF_POWER, color="C3", ls=":", lw=1.0, label="-3 dB (1/$\\sqrt{2}$)")
        if math.isfinite(fr.bandwidth_hz):
            ax_m.axvline(fr.bandwidth_hz, color="C3", ls="--", lw=1.0,
                         label=f"bandwidth {fr.bandwidth_hz:.1f} Hz")
        if reference is not None:
            ax_m.plot(reference.f_hz, reference.magnitude, color="C1", lw=1.2, ls="-.", label="reference")
        ax_m.set_ylim(0.0, 1.5)
        ax_m.set_ylabel("|x_actual / x_demand|  [-]")
        ax_m.set_title(f"(a) magnitude\n{title}" if title else "(a) magnitude")
        ax_m.legend(loc="lower left", fontsize=8)

        ax_p.plot(fr.f_hz, fr.phase_deg, color="C0", label=f"identified, dt = {fr.delay_ms:.2f} ms")
        f_line = np.linspace(0.0, fmax, 200)
        ax_p.plot(f_line, -360.0 * f_line * fr.delay_ms * 1e-3, color="k", ls="--", lw=1.0,
                  label=f"pure delay -360 f dt (dt = {fr.delay_ms:.2f} ms)")
        if reference is not None:
            ax_p.plot(reference.f_hz, reference.phase_deg, color="C1", lw=1.2, ls="-.",
                      label=f"reference, dt = {reference.delay_ms:.2f} ms")
        ax_p.set_xlim(0.0, fmax)
        ax_p.set_xlabel("frequency f  [Hz]")
        ax_p.set_ylabel("phase $\\phi$  [deg]")
        ax_p.set_title("(b) phase")
        ax_p.legend(loc="lower left", fontsize=8)

        fig.tight_layout()
        fig.savefig(path, dpi=120)
    finally:
        fig.clear()
