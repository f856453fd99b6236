"""Landing-impact metrics of a recorded drop (thesis Sec. 3.4, Eq. 2-1).

From the bag's ``landing/*`` topics: peak strut force, maximum stroke, the shock absorber
efficiency A / (F_max D_max) with A the work absorbed up to the maximum stroke (Eq. 2-1), the
peak tyre force and the impact duration (touchdown to tyre lift-off); for a strut test (Ch. 4) the peaks of
the two chamber pressures and the mean and peak valve pressure drop ``P_2 - P_1``.
"""

from __future__ import annotations

import numpy as np


def landing_metrics(series: dict[str, np.ndarray], h: float) -> dict:
    """Metrics of one drop from histories sampled every ``h`` s (sample k at k h)."""
    force = np.asarray(series["landing/strut_force"], dtype=float)
    stroke = np.asarray(series["landing/strut_displacement"], dtype=float)
    n = min(force.size, stroke.size)
    force, stroke = force[:n], stroke[:n]
    k_max = int(np.argmax(stroke))
    f_max, d_max = float(force.max()), float(stroke[k_max])
    work = float(np.sum(0.5 * (force[1:k_max + 1] + force[:k_max]) * np.diff(stroke[:k_max + 1])))
    out = {"peak_force_N": f_max, "max_stroke_m": d_max,
           "efficiency": work / (f_max * d_max) if d_max > 0.0 and f_max > 0.0 else float("nan")}
    if "landing/tyre_force" in series:
        out["peak_tyre_force_N"] = float(np.max(series["landing/tyre_force"]))
    if "landing/pressure_fluid" in series and "landing/pressure_gas" in series:
        p2, p1 = (np.asarray(series[t], dtype=float)[:n] for t in ("landing/pressure_fluid", "landing/pressure_gas"))
        out.update(peak_pressure_fluid_Pa=float(p2.max()), peak_pressure_gas_Pa=float(p1.max()),
                   mean_pressure_drop_Pa=float(np.mean(p2 - p1)), peak_pressure_drop_Pa=float(np.max(p2 - p1)))
    if "landing/tyre_contact" in series:
        contact = np.flatnonzero(np.asarray(series["landing/tyre_contact"]) > 0.5)
        out["duration_s"] = float((contact[-1] + 1) * h) if contact.size else 0.0
    return out
