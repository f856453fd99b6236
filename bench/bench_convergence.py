"""The engine's exchange schedule against the continuous model, at h = 1, 0.5 and 0.25 ms.

For each case and exchange step h the scenario is regenerated at that step (its road is sampled at h, a
realisation of the PSD per h, as :func:`bench_solve_ivp._problem` does) and run by the engine
(``mr_sim.engine.simulate``); the same road samples, held as the engine holds them (z_r = z_k + v_k (t - t_k)
over each sample), drive a continuous reference of the same model:

* ``quarter_car_passive``: the linear quarter car with F = C_p (v_c - v_w), solved exactly (the matrix
  exponential of the system augmented with the held road, exact for a piecewise-linear input);
* ``quarter_car_onoff``: the quarter car with the dynamic MR damper under on/off skyhook, the ODE of
  :func:`bench_solve_ivp._rhs_factory`, DOP853 at rtol 1e-10;
* ``quarter_car_linearised_modified_skyhook``: the same with the controller's own law evaluated
  continuously (:func:`mr_controllers.laws.law`: F_d = D s, s the modified skyhook velocity of Eq. 5-8, the
  current from the force generator with the measured force F = k (x_c - x_w - x1)), DOP853 at rtol 1e-10;
* ``sdof_passive``: the mass isolator on its filtered-noise base with F = C_p (v_m - v_b), solved exactly.

The MR references are DOP853 as scipy's ``solve_ivp`` implements it (its tableau, error norm and step-size
control), compiled with numba (:func:`_dop853`) and restarted at every road sample, where the held road
jumps: solve_ivp with the Python right-hand side took 11-70 s per simulated second here, about 80 minutes
for the six references.  The right-hand side :func:`_mr_rhs` calls :func:`mr_controllers.laws.law`, the
controller's jitable law, compiled with it.  Each MR case is checked once (``convergence_<case>_check``, the
largest state difference relative to the state's range) against ``solve_ivp`` DOP853 on the first
``CHECK_S`` of its road with the Python right-hand side (:func:`bench_solve_ivp._rhs_factory` for on/off,
:func:`_rhs_force_generator` for the force generator).  Without numba the references are ``solve_ivp``.

Each figure is the relative difference (%) of the engine's RMS metric (``SimResult.metrics``, after the
scenario's 2 s skip) from the reference's on the same sample grid: ``convergence_<case>_h<us>_<metric>_pct``.
The engine's model is sampled-data: the controller answers one step late (its computation delay, kept), and
the plant holds the damper force over the step.  Only ``simulate``, the scenario loader and the blocks'
parameters are used, so the script also runs against an older checkout of the workspace (put its packages
on ``PYTHONPATH``) for "before" figures.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from bench_common import report
from mr_controllers import laws
from mr_controllers.laws import law
from mr_core import kernels

DURATION = 20.0
STEPS = (1e-3, 5e-4, 2.5e-4)
CASES = ("quarter_car_passive", "quarter_car_onoff", "quarter_car_linearised_modified_skyhook", "sdof_passive")
REFERENCE_RTOL = 1e-10
#: The compiled reference is checked against solve_ivp over this first part of the road (s).
CHECK_S = 0.3


def _problem(name: str, h: float, duration: float):
    """The engine's run of scenario ``name`` at exchange step ``h``, its parameters and its road samples."""
    import yaml

    from mr_bringup.scenario import parse_scenario, resolve_path
    from mr_sim.engine import build_blocks, simulate

    path = resolve_path(name)
    doc = yaml.safe_load(path.read_text())
    doc["graph"]["h"] = h  # the road is generated at this sample time (another realisation of the PSD)
    scenario = parse_scenario(doc, path, duration=duration)
    blocks, _, _ = build_blocks(scenario)
    params = {**blocks["plant"].params, **{f"d_{k}": v for k, v in blocks["damper"].params.items()},
              **{f"c_{k}": v for k, v in blocks["controller"].params.items()}}
    t0 = time.perf_counter()
    result = simulate(scenario, keep=["road/displacement", "road/velocity"])
    wall = time.perf_counter() - t0
    return scenario, result, params, result.series["road/displacement"], result.series["road/velocity"], wall


def _rms(signals: dict, h: float, skip_s: float) -> dict:
    start = int(round(skip_s / h))
    return {f"rms_{key}": float(np.sqrt(np.mean(x[start:] ** 2))) for key, x in signals.items()}


def _quarter_car(p: dict, xc, vc, xw, vw, force, z, vz, h: float, skip_s: float) -> dict:
    """The quarter car's RMS metrics from its states and damper force on the sample grid."""
    return _rms({"body_acc": (-p["K"] * (xc - xw) - force) / p["M_c"],
                 "tyre_force": p["K_w"] * (z - xw) + p["C_w"] * (vz - vw), "travel": xc - xw}, h, skip_s)


# -- the passive cases: exact --------------------------------------------------------------------------------

def _exact_linear(A: np.ndarray, b_z: np.ndarray, b_v: np.ndarray, z: np.ndarray, vz: np.ndarray,
                  h: float) -> np.ndarray:
    """States (rows: samples) of ``x' = A x + b_z z_r + b_v v_r`` from rest, the road held as the engine holds it.

    Over each sample the input is linear in time, so one step of the system augmented with
    ``z_r' = v_r, v_r' = 0`` is its matrix exponential (no discretisation error).
    """
    from scipy.linalg import expm

    ns = A.shape[0]
    M = np.zeros((ns + 2, ns + 2))
    M[:ns, :ns], M[:ns, ns], M[:ns, ns + 1], M[ns, ns + 1] = A, b_z, b_v, 1.0
    phi = expm(M * h)
    pxx, pxz, pxv = phi[:ns, :ns], phi[:ns, ns], phi[:ns, ns + 1]
    drive = np.outer(z[:-1], pxz) + np.outer(vz[:-1], pxv)
    x = np.zeros((z.size, ns))
    for k in range(z.size - 1):
        x[k + 1] = pxx @ x[k] + drive[k]
    return x


def _quarter_car_passive(p: dict, z, vz, h: float, skip_s: float) -> dict:
    Mc, Mw, K, Kw, Cw, Cp = p["M_c"], p["M_w"], p["K"], p["K_w"], p["C_w"], p["d_C_p"]
    A = np.array([[0.0, 1.0, 0.0, 0.0],
                  [-K / Mc, -Cp / Mc, K / Mc, Cp / Mc],
                  [0.0, 0.0, 0.0, 1.0],
                  [K / Mw, Cp / Mw, -(K + Kw) / Mw, -(Cp + Cw) / Mw]])
    xc, vc, xw, vw = _exact_linear(A, np.array([0.0, 0.0, 0.0, Kw / Mw]), np.array([0.0, 0.0, 0.0, Cw / Mw]),
                                   z, vz, h).T
    return _quarter_car(p, xc, vc, xw, vw, Cp * (vc - vw), z, vz, h, skip_s)


def _sdof_passive(p: dict, z, vz, h: float, skip_s: float) -> dict:
    M, K, Cp = p["M"], p["K_iso"], p["d_C_p"]
    A = np.array([[0.0, 1.0], [-K / M, -Cp / M]])
    x, v = _exact_linear(A, np.array([0.0, K / M]), np.array([0.0, Cp / M]), z, vz, h).T
    return _rms({"body_acc": (-K * (x - z) - Cp * (v - vz)) / M, "travel": x - z}, h, skip_s)


# -- the MR cases: DOP853 ------------------------------------------------------------------------------------

def _rhs_force_generator(p: dict, z: np.ndarray, vz: np.ndarray, h: float):
    """:func:`bench_solve_ivp._rhs_factory` (plain Python floats) with the controller's own law
    (:func:`mr_controllers.laws.law`) for the current command: of the velocities and the measured force."""
    from bench_solve_ivp import _rhs_factory

    gains, d_imax = _law_args(p), p["d_I_max"]

    def command(vc, vw, force):
        current, _ = law(*gains, vc, vc - vw, force)
        return min(max(float(current), 0.0), d_imax)  # the damper clips its command to [0, I_max]

    return _rhs_factory(p, z, vz, h, command)


def _law_args(p: dict) -> tuple:
    """The arguments of :func:`laws.law` before the measurements, as the controller block passes them."""
    strategy = p["c_strategy"]
    return (laws.STRATEGIES.index(strategy), p["c_alpha"] if strategy in laws.HONOURS_ALPHA else 0.0,
            p["c_I_max"], p["c_I_ol"], p["c_D"], p["c_G"], p["c_B"])


_PLANT_DAMPER = ("M_c", "M_w", "K", "K_w", "C_w", "d_k", "d_m_f", "d_C_pre", "d_C_post", "d_F_y0", "d_F_ysat",
                 "d_I_sat", "d_tau", "d_I_max")


def _packed(p: dict) -> np.ndarray:
    """The constants of :func:`_mr_rhs`: plant and damper (``_PLANT_DAMPER``), then the law's arguments."""
    return np.array([float(p[key]) for key in _PLANT_DAMPER] + [float(v) for v in _law_args(p)])


@kernels.jitable
def _mr_rhs(c, tau, y, zk, vk, dy):
    """The quarter car + dynamic MR damper + the controller's law, y = (x_c, v_c, x_w, v_w, x1, u, I_eff), at
    ``tau`` into a road sample that starts at ``zk`` with velocity ``vk``: ``dy = y'`` (compiled; constants ``c``
    from :func:`_packed`).  The equations of :func:`bench_solve_ivp._rhs_factory`."""
    xc, vc, xw, vw, x1, u, ieff = y[0], y[1], y[2], y[3], y[4], y[5], y[6]
    force = c[5] * (xc - xw - x1)
    current, _ = law(int(c[14]), c[15], c[16], c[17], c[18], c[19], c[20], vc, vc - vw, force)
    i_cmd = min(max(current, 0.0), c[13])
    fy = c[9] + c[10] * math.tanh(ieff / c[11])
    chi = c[8] * u + max(-fy, min(fy, (c[7] - c[8]) * u))
    dy[0] = vc
    dy[1] = (-c[2] * (xc - xw) - force) / c[0]
    dy[2] = vw
    dy[3] = (c[2] * (xc - xw) + force - c[3] * (xw - (zk + vk * tau)) - c[4] * (vw - vk)) / c[1]
    dy[4] = u
    dy[5] = (force - chi) / c[6]
    dy[6] = (i_cmd - ieff) / c[12]


def _dop853(c, y0, z, vz, h, rtol, atol, a, b, cs, e3, e5, out):
    """DOP853 (scipy's tableau ``a, b, cs, e3, e5``, error norm and step control) on :func:`_mr_rhs` from ``y0``
    over the road samples ``z, vz`` of step ``h``, restarted at every sample (where the held road jumps);
    ``out[k]`` = the state at k h.  Returns the number of right-hand side evaluations."""
    n, ns = y0.size, b.size
    stages = np.empty((ns + 1, n))
    y, y_new, yt = y0.copy(), np.empty(n), np.empty(n)
    out[0] = y
    step, exponent, evaluations = h, -1.0 / 8.0, 0
    for k in range(z.size - 1):
        zk, vk = z[k], vz[k]
        _mr_rhs(c, 0.0, y, zk, vk, stages[0])
        evaluations += 1
        tau = 0.0
        done = False
        while not done:
            rejected = False
            while True:
                rest = h - tau
                clipped = step >= rest
                dt = rest if clipped else step
                if dt < 1e-12 * h:
                    raise RuntimeError("DOP853: step size too small")
                for s in range(1, ns):
                    for i in range(n):
                        acc = 0.0
                        for j in range(s):
                            acc += a[s, j] * stages[j, i]
                        yt[i] = y[i] + dt * acc
                    _mr_rhs(c, tau + cs[s] * dt, yt, zk, vk, stages[s])
                for i in range(n):
                    acc = 0.0
                    for j in range(ns):
                        acc += b[j] * stages[j, i]
                    y_new[i] = y[i] + dt * acc
                _mr_rhs(c, tau + dt, y_new, zk, vk, stages[ns])
                evaluations += ns
                err5, err3 = 0.0, 0.0
                for i in range(n):
                    scale = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                    s5, s3 = 0.0, 0.0
                    for j in range(ns + 1):
                        s5 += e5[j] * stages[j, i]
                        s3 += e3[j] * stages[j, i]
                    err5 += (s5 / scale) ** 2
                    err3 += (s3 / scale) ** 2
                err = 0.0 if err5 == 0.0 and err3 == 0.0 else dt * err5 / math.sqrt((err5 + 0.01 * err3) * n)
                if err < 1.0:
                    factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** exponent)
                    if rejected:
                        factor = min(1.0, factor)
                    step = max(step, dt * factor) if clipped else dt * factor  # a clipped step keeps its proposal
                    break
                step = dt * max(0.2, 0.9 * err ** exponent)
                rejected = True
            y[:] = y_new
            tau += dt
            done = clipped
            stages[0] = stages[ns]  # first same as last
        out[k + 1] = y
    return evaluations


_COMPILED = []


def _integrate(p: dict, z: np.ndarray, vz: np.ndarray, h: float) -> tuple[np.ndarray, int]:
    """The MR quarter car's states (rows: samples) on the road ``z, vz`` from rest: :func:`_dop853`, compiled."""
    from scipy.integrate import DOP853

    if not _COMPILED:
        _COMPILED.append(kernels.kernel(_dop853).compiled)  # registers laws.law and _mr_rhs with numba
    out = np.empty((z.size, 7))
    evaluations = _COMPILED[0](_packed(p), np.zeros(7), np.ascontiguousarray(z, dtype=float),
                               np.ascontiguousarray(vz, dtype=float), h, REFERENCE_RTOL, REFERENCE_RTOL * 1e-3,
                               DOP853.A, DOP853.B, DOP853.C, DOP853.E3, DOP853.E5, out)
    return out, evaluations


def _solve_ivp(factory, p: dict, z: np.ndarray, vz: np.ndarray, h: float) -> np.ndarray:
    """The same with scipy's ``solve_ivp`` DOP853 on the plain-Python right-hand side ``factory(p, z, vz, h)``."""
    from scipy.integrate import solve_ivp

    grid = np.arange(z.size) * h
    sol = solve_ivp(factory(p, z, vz, h), (0.0, grid[-1]), np.zeros(7), method="DOP853", t_eval=grid,
                    rtol=REFERENCE_RTOL, atol=REFERENCE_RTOL * 1e-3)
    if not sol.success:
        raise RuntimeError(f"solve_ivp DOP853: {sol.message}")
    return sol.y.T


def _mr(factory):
    """The reference of an MR case whose plain-Python right-hand side is ``factory``."""

    def reference(p: dict, z, vz, h: float, skip_s: float) -> dict:
        y = _integrate(p, z, vz, h)[0] if kernels.ENABLED else _solve_ivp(factory, p, z, vz, h)
        xc, vc, xw, vw, x1 = y[:, :5].T
        return _quarter_car(p, xc, vc, xw, vw, p["d_k"] * (xc - xw - x1), z, vz, h, skip_s)

    reference.factory = factory
    return reference


def _check(factory, p: dict, z, vz, h: float) -> tuple[float, float]:
    """The compiled reference against ``solve_ivp`` over the first ``CHECK_S``: the largest state difference
    relative to that state's range, and solve_ivp's wall time."""
    n = int(round(CHECK_S / h)) + 1
    z, vz = z[:n], vz[:n]
    mine, _ = _integrate(p, z, vz, h)
    t0 = time.perf_counter()
    theirs = _solve_ivp(factory, p, z, vz, h)
    wall = time.perf_counter() - t0
    return float(np.max(np.abs(mine - theirs).max(axis=0) / np.abs(theirs).max(axis=0))), wall


def _references():
    from bench_solve_ivp import _rhs_factory

    return {"quarter_car_passive": ("exact", _quarter_car_passive),
            "quarter_car_onoff": ("DOP853", _mr(_rhs_factory)),
            "quarter_car_linearised_modified_skyhook": ("DOP853", _mr(_rhs_force_generator)),
            "sdof_passive": ("exact", _sdof_passive)}


def run(results: dict) -> None:
    print(f"exchange schedule vs the continuous model ({DURATION:g} s per run, RMS after the skip; "
          "engine minus reference, % of the reference)", file=sys.stderr, flush=True)
    t_suite = time.perf_counter()
    references = _references()
    if kernels.ENABLED:
        t0 = time.perf_counter()
        _integrate(_problem(CASES[1], STEPS[0], 3.0)[2], np.zeros(3), np.zeros(3), STEPS[0])
        print(f"  compiled DOP853 reference ready in {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    table = {}
    for case in CASES:
        method, reference = references[case]
        if method == "DOP853":
            method += f" rtol {REFERENCE_RTOL:g}" + (", compiled" if kernels.ENABLED else " (solve_ivp)")
        print(f" {case}: reference {method}", file=sys.stderr, flush=True)
        for h in STEPS:
            scenario, engine, p, z, vz, engine_wall = _problem(case, h, DURATION)
            if h == STEPS[0] and kernels.ENABLED and hasattr(reference, "factory"):
                dev, wall = _check(reference.factory, p, z, vz, h)
                report(results, f"convergence_{case}_check", dev,
                       f"check: compiled DOP853 vs solve_ivp DOP853 ({wall:.0f} s) over the first {CHECK_S:g} s, "
                       f"largest state difference {dev:.1e} of the state's range")
            t0 = time.perf_counter()
            ref = reference(p, z, vz, h, scenario.skip_s)
            ref_wall = time.perf_counter() - t0
            us = int(round(h * 1e6))
            parts = []
            for metric, value in ref.items():
                pct = 100.0 * (engine.metrics[metric] / value - 1.0)
                results[f"convergence_{case}_h{us}_{metric}_pct"] = pct
                table[case, metric, h] = pct
                parts.append(f"{metric} {pct:+.3f} % (ref {value:.5g})")
            report(results, f"convergence_{case}_h{us}_reference_s", ref_wall,
                   f"h = {h * 1e3:g} ms: " + ", ".join(parts)
                   + f"; engine {engine_wall:.2f} s ({engine.backend}), reference {ref_wall:.1f} s")
    wall = time.perf_counter() - t_suite
    print(_table(table), file=sys.stderr, flush=True)
    report(results, "convergence_wall_s", wall, f"convergence suite: {wall:.0f} s")


def _table(table: dict) -> str:
    rows = [f"  {'case':<42} {'metric':<16}" + "".join(f"{f'{h * 1e3:g} ms':>10}" for h in STEPS)]
    for case in CASES:
        for metric in dict.fromkeys(m for c, m, _ in table if c == case):
            rows.append(f"  {case:<42} {metric:<16}" + "".join(f"{table[case, metric, h]:>+9.3f}%" for h in STEPS))
    return "\n".join(rows)


if __name__ == "__main__":
    run({})
