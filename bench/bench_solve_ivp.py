"""The offline engine against scipy ``solve_ivp`` at equal accuracy (issue 7).

The model is the quarter car (thesis Table 5-2) with the dynamic MR damper (Sec. 5.2) under on/off
skyhook (Eqs. 5-3/5-4, I_max = 0.08 A, the ``quarter_car_onoff`` scenario) on 60 s of motorway, written
as a user of scipy would: one ODE right-hand side in plain Python floats, with the damper's fluid state
(x1, u = x1'), the lagged current I_eff and the on/off law switching continuously::

    M_c x_c'' = -K (x_c - x_w) - F,      M_w x_w'' = K (x_c - x_w) + F - K_w (x_w - z_r) - C_w (x_w' - z_r')
    F = k (x_c - x_w - x1),   m_f u' = F - chi(u, I_eff),   tau I_eff' = I_cmd - I_eff,
    I_cmd = I_max if v_c (x_c' - x_w') > 0 else 0

with the road of the scenario held as the engine holds it (z_r = z_k + v_k (t - t_k) over each sample).
The reference is DOP853 at rtol 1e-10.  Each method's accuracy is the worst relative error of the three
RMS metrics (body acceleration, dynamic tyre force, working space, after 2 s) against the reference; for
RK45 and LSODA the loosest rtol of a ladder that is within 1 % is timed.  The engine integrates the
graph's sampled-data model (1 ms exchange step, DESIGN 4: the controller and the damper answer one step
late and the plant holds the force), whose own discretisation error is measured against the same run with
8x finer damper substeps (the plant step is exact); how far that model lies from the continuous one is
reported separately (``sampled_vs_continuous_pct``), it is a property of the model, not of the solver.
``speedup_vs_solve_ivp`` is the faster solve_ivp method's wall time over the engine's (best of 5 runs).
``speedup_vs_solve_ivp_continuous`` repeats the comparison on the continuous model itself: the engine at
``FINE_H`` = 0.25 ms, where its sampled-data model is within 1 % of the continuous reference, and
everything on the road sampled at that step (a new reference, about 3 minutes).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from bench_common import report

DURATION = 60.0
SKIP_S = 2.0
TOLERANCE = 0.01
#: The engine's exchange step that brings its sampled-data model within TOLERANCE of the continuous one.
FINE_H = 2.5e-4
LADDER = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)


def _problem(h: float):
    """The scenario at exchange step ``h``, its parameters and its road samples."""
    import yaml

    from mr_bringup.scenario import parse_scenario, resolve_path
    from mr_sim.engine import build_blocks, simulate

    path = resolve_path("quarter_car_onoff")
    doc = yaml.safe_load(path.read_text())
    doc["graph"]["h"] = h  # the road is generated at this sample time (another realisation of the PSD)
    scenario = parse_scenario(doc, path, duration=DURATION)
    blocks, _, _ = build_blocks(scenario)
    params = {**blocks["plant"].params, **{f"d_{k}": v for k, v in blocks["damper"].params.items()},
              **{f"c_{k}": v for k, v in blocks["controller"].params.items()}}
    road = simulate(scenario, keep=["road/displacement", "road/velocity"])
    return scenario, params, road.series["road/displacement"], road.series["road/velocity"]


def _rhs_factory(p: dict, z: np.ndarray, vz: np.ndarray, h: float, command=None):
    """The right-hand side ``f(t, y)``, y = (x_c, v_c, x_w, v_w, x1, u, I_eff), in plain Python floats.

    ``command(v_c, v_w, F) -> I_cmd`` is the controller (default: the on/off skyhook of the module docstring)."""
    Mc, Mw, K, Kw, Cw = p["M_c"], p["M_w"], p["K"], p["K_w"], p["C_w"]
    k, mf, c_pre, c_post = p["d_k"], p["d_m_f"], p["d_C_pre"], p["d_C_post"]
    fy0, fysat, isat, tau = p["d_F_y0"], p["d_F_ysat"], p["d_I_sat"], p["d_tau"]
    i_max = min(p["c_I_max"], p["d_I_max"])
    if command is None:
        def command(vc, vw, force):
            return i_max if vc * (vc - vw) > 0.0 else 0.0
    zl, vl, last = z.tolist(), vz.tolist(), z.size - 1

    def rhs(t, y):
        xc, vc, xw, vw, x1, u, ieff = y
        j = min(int(t / h), last)
        zr = zl[j] + vl[j] * (t - j * h)
        force = k * (xc - xw - x1)
        fy = fy0 + fysat * math.tanh(ieff / isat)
        chi = c_post * u + max(-fy, min(fy, (c_pre - c_post) * u))
        i_cmd = command(vc, vw, force)
        return (vc, (-K * (xc - xw) - force) / Mc, vw,
                (K * (xc - xw) + force - Kw * (xw - zr) - Cw * (vw - vl[j])) / Mw,
                u, (force - chi) / mf, (i_cmd - ieff) / tau)

    return rhs


def _metrics(p: dict, y: np.ndarray, z: np.ndarray, vz: np.ndarray, h: float) -> dict:
    """RMS metrics of a solution sampled on the exchange grid (rows: samples; after ``SKIP_S``)."""
    xc, vc, xw, vw, x1 = y[:5]
    force = p["d_k"] * (xc - xw - x1)
    signals = {"rms_body_acc": (-p["K"] * (xc - xw) - force) / p["M_c"],
               "rms_tyre_force": p["K_w"] * (z - xw) + p["C_w"] * (vz - vw), "rms_travel": xc - xw}
    start = int(round(SKIP_S / h))
    return {key: float(np.sqrt(np.mean(x[start:] ** 2))) for key, x in signals.items()}


def _solve(method: str, rtol: float, p, z, vz, h) -> tuple[dict, float, int]:
    from scipy.integrate import solve_ivp

    grid = np.arange(z.size) * h
    rhs = _rhs_factory(p, z, vz, h)
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, grid[-1]), np.zeros(7), method=method, t_eval=grid, rtol=rtol, atol=rtol * 1e-3)
    wall = time.perf_counter() - t0
    if not sol.success:
        raise RuntimeError(f"solve_ivp {method} rtol={rtol}: {sol.message}")
    return _metrics(p, sol.y, z, vz, h), wall, int(sol.nfev)


def _error(metrics: dict, ref: dict) -> float:
    return max(abs(metrics[k] / ref[k] - 1.0) for k in ref)


def _engine(scenario, repeat: int = 5):
    """The engine's result and its best wall time of ``repeat`` runs (after one that loads the loop)."""
    from mr_sim.engine import simulate

    simulate(scenario, keep=None)
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = simulate(scenario, keep=None)
        walls.append(time.perf_counter() - t0)
    return result, min(walls)


def _solve_ivp_at_tolerance(p, z, vz, h, ref, results: dict, tag: str) -> dict:
    """RK45 and LSODA at the loosest rtol of LADDER within TOLERANCE of ``ref``: ``{method: wall_s}``."""
    walls = {}
    for method in ("RK45", "LSODA"):
        for rtol in LADDER:
            metrics, wall, nfev = _solve(method, rtol, p, z, vz, h)
            err = _error(metrics, ref)
            print(f"  {method} rtol {rtol:g}: {wall:.2f} s, {nfev} evaluations, worst RMS error {100 * err:.2f} %",
                  file=sys.stderr, flush=True)
            if err <= TOLERANCE:
                walls[method] = wall
                results[f"solve_ivp_{method.lower()}_s{tag}"] = wall
                results[f"solve_ivp_{method.lower()}_rtol{tag}"] = rtol
                break
    return walls


def _reference(p, z, vz, h) -> dict:
    ref, wall, _ = _solve("DOP853", 1e-10, p, z, vz, h)
    print(f"  continuous reference, DOP853 rtol 1e-10 (road sampled every {h * 1e3:g} ms): {wall:.1f} s, "
          + ", ".join(f"{k} {v:.6g}" for k, v in ref.items()), file=sys.stderr, flush=True)
    return ref


def run(results: dict) -> None:
    print("offline engine vs scipy solve_ivp (quarter car + dynamic MR damper + on/off skyhook, 60 s motorway)",
          file=sys.stderr)
    scenario, p, z, vz = _problem(1e-3)
    h = scenario.h
    ref = _reference(p, z, vz, h)
    walls = _solve_ivp_at_tolerance(p, z, vz, h, ref, results, "")
    engine, engine_wall = _engine(scenario)
    own_err = _error(engine.metrics, _engine(scenario.with_params("damper", n_sub=64), repeat=1)[0].metrics)
    report(results, "engine_error_vs_own_reference", own_err,
           f"engine (h = {h * 1e3:g} ms, {engine.backend}): {engine_wall:.3f} s (best of 5), worst RMS error "
           f"{100 * own_err:.3f} % against itself with 8x finer damper substeps")
    model_err = _error(engine.metrics, ref)
    report(results, "sampled_vs_continuous_pct", 100 * model_err,
           f"the engine's sampled-data model (controller and damper answer one {h * 1e3:g} ms step late, force held) "
           f"differs from the continuous one by {100 * model_err:.1f} % (worst RMS metric)")
    fastest = min(walls.values())
    report(results, "speedup_vs_solve_ivp", fastest / engine_wall,
           f"speed-up, each within {100 * TOLERANCE:g} % of its own model's tight solution: "
           f"{fastest / engine_wall:.0f}x over the faster solve_ivp ({_walls(walls)}; engine {engine_wall:.3f} s)")

    fine = FINE_H
    scenario, p, z, vz = _problem(fine)
    ref = _reference(p, z, vz, fine)
    engine, engine_wall = _engine(scenario)
    err = _error(engine.metrics, ref)
    report(results, "engine_fine_error_vs_continuous", err,
           f"engine at h = {fine * 1e3:g} ms: {engine_wall:.3f} s, worst RMS error {100 * err:.2f} % against the "
           "continuous reference")
    walls = _solve_ivp_at_tolerance(p, z, vz, fine, ref, results, "_fine")
    fastest = min(walls.values())
    report(results, "speedup_vs_solve_ivp_continuous", fastest / engine_wall,
           f"speed-up on the continuous model, both within {100 * TOLERANCE:g} % of its reference: "
           f"{fastest / engine_wall:.0f}x ({_walls(walls)}; engine at h = {fine * 1e3:g} ms {engine_wall:.3f} s)"
           + ("" if err <= TOLERANCE else " -- engine outside the tolerance"))


def _walls(walls: dict) -> str:
    return ", ".join(f"{m} {w:.1f} s" for m, w in walls.items())
