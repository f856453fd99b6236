"""``mrs tune-fl``: find the force generator gains G and B for the damper model (thesis Sec. 5.3).

The damper is driven on the displacement rig (scenario ``fl_rig``: broadband 0-25 Hz
displacement, Sec. 5.4 / Fig. 5-5) while the controller demands a viscous force F_d = D v
(Eq. 5-1) through the semi-active force generator (Fig. 5-3(a)).  The tracking error of one
(G, B) is the normalised RMS error between the damper force and the ideal viscous force,

    e(G, B) = mean over D of  RMS(F - D v) / RMS(D v),

over the set-point gains D = 2-10 kNs/m that the thesis validated (Fig. 5-6).  All (G, B, D)
combinations run as one vectorised batch on the offline engine: a coarse log-spaced grid, then
a finer grid around the best point.

``--damper`` picks the damper and the thesis' gains for it (:data:`DAMPERS`): ``rd1005`` (the Ch. 5
RD-1005-3 set, broadband rig, thesis G = 0.0015 A/N, B = 0.6) or ``carrera`` (the Sec. 6.4 Carrera
set with its 0.36 force scaling, the Fig. 6-12 sine 5 mm / 4 Hz, thesis G = 0.001 A/N, B = 0.8, over
D = 4-8 kNs/m: the Fig. 6-12 responses at 2 and 10 kNs/m are the device's limits, not tracking tests).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mr_bringup.progress import Progress
from mr_bringup.scenario import Scenario, load_scenario
from mr_sim.engine import simulate

D_VALUES = (2000.0, 4000.0, 6000.0, 8000.0, 10000.0)
THESIS_G, THESIS_B = 0.0015, 0.6


@dataclass(frozen=True)
class Damper:
    """A damper's tuning set-up: its rig scenario, the set-point gains D and the thesis' gains for it."""

    scenario: str
    d_values: tuple[float, ...]
    thesis_G: float  # A/N
    thesis_B: float


DAMPERS = {"rd1005": Damper("fl_rig", D_VALUES, THESIS_G, THESIS_B),
           "carrera": Damper("fl_rig_carrera", (4000.0, 6000.0, 8000.0), 0.001, 0.8)}


def tracking_errors(scenario: Scenario, G, B, D) -> np.ndarray:
    """Normalised RMS tracking error of F_d = D v for each batch element (after the skip time)."""
    G, B, D = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (G, B, D)))
    start = int(round(scenario.skip_s / scenario.h))
    err = np.zeros(G.size)
    ref = np.zeros(G.size)

    def observe(k, bus):
        if k >= start:
            target = D * bus["damper/velocity"]
            err[:] += (bus["damper/force"] - target) ** 2
            ref[:] += target ** 2

    simulate(scenario, batch={"controller": {"G": G, "B": B, "D": D}}, keep=None, observe=observe)
    return np.sqrt(err / ref)


def _grid_errors(scenario, g_values, b_values, d_values) -> np.ndarray:
    g, b, d = np.meshgrid(g_values, b_values, d_values, indexing="ij")
    e = tracking_errors(scenario, g.ravel(), b.ravel(), d.ravel()).reshape(g.shape)
    return e.mean(axis=2)


def tune(scenario_name: str | None = None, duration: float | None = None, d_values=None,
         show_progress: bool = True, damper: str = "rd1005") -> dict:
    """Grid-search G and B for ``damper`` (a key of :data:`DAMPERS`) on its rig scenario (or ``scenario_name``);
    return them with the error achieved and the thesis gains' error."""
    if damper not in DAMPERS:
        raise ValueError(f"unknown damper {damper!r}; known: {', '.join(DAMPERS)}")
    setup = DAMPERS[damper]
    d_values = setup.d_values if d_values is None else d_values
    scenario = load_scenario(scenario_name or setup.scenario, duration=duration)
    progress = Progress(3, "tune-fl") if show_progress else None
    g1 = np.geomspace(1e-4, 3e-3, 12)
    b1 = np.array([0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0])
    e1 = _grid_errors(scenario, g1, b1, d_values)
    i, j = np.unravel_index(np.argmin(e1), e1.shape)
    if progress:
        progress.advance()
    g2 = np.geomspace(g1[max(i - 1, 0)], g1[min(i + 1, g1.size - 1)], 9)
    b2 = np.linspace(b1[max(j - 1, 0)], b1[min(j + 1, b1.size - 1)], 9)
    e2 = _grid_errors(scenario, g2, b2, d_values)
    i, j = np.unravel_index(np.argmin(e2), e2.shape)
    G, B = float(g2[i]), float(b2[j])
    if progress:
        progress.advance()
    d = np.asarray(d_values)
    per_d = tracking_errors(scenario, np.r_[np.full(d.size, G), np.full(d.size, setup.thesis_G)],
                            np.r_[np.full(d.size, B), np.full(d.size, setup.thesis_B)], np.r_[d, d])
    if progress:
        progress.advance()
    return {
        "G": G, "B": B, "error_pct": 100.0 * float(per_d[: d.size].mean()),
        "per_gain": [{"D": float(dv), "error_pct": 100.0 * float(e)} for dv, e in zip(d, per_d[: d.size])],
        "thesis_gains": {"G": setup.thesis_G, "B": setup.thesis_B, "error_pct": 100.0 * float(per_d[d.size:].mean()),
                         "per_gain": [{"D": float(dv), "error_pct": 100.0 * float(e)}
                                      for dv, e in zip(d, per_d[d.size:])]},
        "damper": damper, "scenario": scenario.name, "duration_s": scenario.duration,
    }
