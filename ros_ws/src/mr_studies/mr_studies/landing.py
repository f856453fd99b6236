"""``mrs study landing``: the I-23 MR landing gear study of thesis Sec. 3.6 (Figs. 3-12, 3-16 to 3-18).

Every drop runs on the offline engine (``landing_impact.drop_tool``, solver ``"engine"``): the drop-test
plant (Sec. 3.4, Eqs. 3-9 to 3-13) and the strut (Sec. 3.3, Eqs. 3-1 to 3-8) as compiled blocks on the
exchange schedule of the ROS graph, at the exchange step of the worst-case scenario ``landing_i23_mr``
(50 us), each sweep as one batch.  One monolithic stiff reference (scipy Radau) of the worst case is the
cross-check, reported beside the engine's numbers (``radau_cross_check``; ``solver_of`` names the solver of
every result).  Measured against the Radau study this replaced, every point of every sweep agrees within
0.04 % on peak force, 0.02 % on stroke and 0.16 % on Q_max (docs/landing_study.md):

* gap sweep (Sec. 3.6.2, Fig. 3-12): the preliminary valve (d = 30 mm per the DESIGN errata,
  delta = 0.5 of l_t = 45 mm) at 55 kPa in the worst-case drop (473 kg, 2.43 m/s); the gap of
  least peak force and its dP_max and Q_max (thesis: 0.57 mm, 12.2 MPa at 2e-3 m^3/s);
* soft (473 kg, 1 m/s) and very soft (284 kg, 1 m/s) impacts of the optimised valve (Table 3-3)
  with the constant yield stress of least peak force (Sec. 3.6.5, Fig. 3-18; thesis: about 6 kPa
  for the soft impact);
* bulk-modulus sensitivity of the optimised MR strut (Fig. 3-17);
* the passive strut (orifice, C_d = 0.52) against the MR worst case (Fig. 3-16).
"""

from __future__ import annotations

import json
import pathlib
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from landing_impact.drop_test import DROP_PRESETS
from landing_impact.drop_tool import MR_VALVES, SUMMARY_KEYS, drop, drop_case, run_drops, strut_parameters
from mr_bringup.progress import Progress
from mr_bringup.scenario import load_scenario
from mr_studies.common import markdown_table, param

GAPS_MM = tuple(np.round(np.linspace(0.50, 0.66, 9), 3))
YIELDS_KPA = tuple(np.round(np.linspace(0.0, 20.0, 11), 1))
BULK_GPA = (1.7, 1.0, 0.5, 0.3)
PRELIMINARY_VALVE = dict(valve_mean_diameter=30e-3, valve_active_length=22.5e-3, valve_inactive_length=22.5e-3)
IMPACTS = {"soft": dict(sink=1.0, mass=473.0), "very_soft": dict(sink=1.0, mass=284.0)}
GAP_SWEEP_TAU_Y = 55e3  # Pa: the yield stress of the gap sweep (Sec. 3.6.2)
PASSIVE_CD = 0.52  # discharge coefficient of the passive strut's orifice (Fig. 3-16)
GRAPH_SCENARIO = "landing_i23_mr"  # the ROS graph of the worst case; its exchange step is the engine's
SOLVERS = {"engine": "the offline engine, with the DropTest, OleoStrut and open-loop yield-stress blocks compiled, on "
                     "the ROS graph's exchange schedule",
           "radau": "the monolithic stiff reference (drop test and strut as one ODE, scipy Radau at rtol 1e-9)"}
RADAU_LABEL = "MR, monolithic Radau reference"
SOLVER_OF = {"gap_sweep": "engine", "soft": "engine", "very_soft": "engine", "bulk_modulus": "engine",
             "mr_worst_case": "engine", "passive": "engine", "radau_cross_check": "radau"}


def _summary(run) -> dict:
    return {k: float(run.summary[k]) for k in SUMMARY_KEYS}


def _engine(cases: list, h: float, progress) -> list:
    """The drops of ``cases`` on the engine at the exchange step ``h`` (s), as one batch."""
    out = run_drops(cases, "engine", h)
    if progress:
        progress.advance(len(cases))
    return out


def gap_sweep(h: float, progress=None) -> tuple[dict, dict]:
    mr = strut_parameters("i23", "mr")
    cases = [({**mr, **PRELIMINARY_VALVE, "valve_gap": gap * 1e-3}, dict(DROP_PRESETS["i23"]), GAP_SWEEP_TAU_Y)
             for gap in GAPS_MM]
    runs = {gap: run for gap, (_, run) in zip(GAPS_MM, _engine(cases, h, progress))}
    points = [{"gap_mm": g, **_summary(r)} for g, r in runs.items()]
    best = min(points, key=lambda p: p["peak_force_N"])
    return {"best_gap_mm": best["gap_mm"], "dP_max_mpa": best["dP_max_mpa"], "Q_max_m3s": best["Q_max_m3s"],
            "peak_force_N": best["peak_force_N"], "points": points}, runs


def yield_sweep(impact: str, h: float, progress=None) -> tuple[dict, dict]:
    cases = [drop_case("i23", "mr", yield_kpa=tau, **IMPACTS[impact]) for tau in YIELDS_KPA]
    runs = {tau: run for tau, (_, run) in zip(YIELDS_KPA, _engine(cases, h, progress))}
    points = [{"yield_kpa": t, **_summary(r)} for t, r in runs.items()]
    best = min(points, key=lambda p: p["peak_force_N"])
    return {"best_yield_kpa": best["yield_kpa"], **{k: best[k] for k in SUMMARY_KEYS}, "points": points}, runs


def run(out: pathlib.Path, duration: float | None = None, show_progress: bool = True) -> dict:
    """``duration`` is accepted for the common study interface; every drop ends at its own end (lift-off, or the
    end of the impact stroke)."""
    out.mkdir(parents=True, exist_ok=True)
    h = load_scenario(GRAPH_SCENARIO).h
    progress = Progress(len(GAPS_MM) + 2 * len(YIELDS_KPA) + len(BULK_GPA) + 2, "study landing") \
        if show_progress else None
    # The Radau reference (Python, holding the GIL) runs beside the sweeps, whose compiled loop releases the GIL:
    # on a second core it costs no wall time.
    with ThreadPoolExecutor(max_workers=1) as pool:
        reference = pool.submit(drop, "i23", "mr", solver="radau")
        gaps, gap_runs = gap_sweep(h, progress)
        soft, soft_runs = yield_sweep("soft", h, progress)
        very_soft, very_soft_runs = yield_sweep("very_soft", h, progress)
        bulk = _engine([drop_case("i23", "mr", bulk_gpa=b) for b in BULK_GPA], h, progress)
        bulk_runs = {b: run for b, (_, run) in zip(BULK_GPA, bulk)}
        (mr_summary, mr_run), (passive_summary, passive_run) = _engine(
            [drop_case("i23", "mr"), drop_case("i23", "passive", cd=PASSIVE_CD)], h, progress)
        radau_summary, radau_run = reference.result()
    result = {"gap_sweep": gaps, "soft": soft, "very_soft": very_soft, "passive": passive_summary,
              "mr_worst_case": mr_summary,
              "bulk_modulus": [{"bulk_gpa": b, **_summary(r)} for b, r in bulk_runs.items()],
              "radau_cross_check": {"radau": radau_summary, "engine": mr_summary,
                                    "engine_vs_radau_pct": {k: 100.0 * (mr_summary[k] / radau_summary[k] - 1.0)
                                                            for k in SUMMARY_KEYS}},
              "engine_h": h, "solvers": SOLVERS, "solver_of": SOLVER_OF}
    result["plots"] = [str(p) for p in (
        _force_plots({f"h = {g:g} mm": r for g, r in gap_runs.items()}, out / "fig_3_12_gap_sweep.png",
                     f"Worst-case impact, preliminary valve, {GAP_SWEEP_TAU_Y / 1e3:g} kPa: valve gap sweep "
                     "(Fig. 3-12)"),
        _force_plots({f"MR (optimised valve, {MR_VALVES['i23'][2] / 1e3:g} kPa)": mr_run, RADAU_LABEL: radau_run,
                      f"passive (C_d {PASSIVE_CD:g})": passive_run},
                     out / "fig_3_16_mr_vs_passive.png", "Worst-case impact: MR and passive strut (Fig. 3-16)",
                     dashed=(RADAU_LABEL,)),
        _force_plots({f"beta = {b:g} GPa": r for b, r in bulk_runs.items()}, out / "fig_3_17_bulk_modulus.png",
                     "Worst-case impact: fluid bulk modulus (Fig. 3-17)"),
        _force_plots({f"soft, {soft['best_yield_kpa']:g} kPa": soft_runs[soft["best_yield_kpa"]],
                      f"very soft, {very_soft['best_yield_kpa']:g} kPa": very_soft_runs[very_soft["best_yield_kpa"]]},
                     out / "fig_3_18_soft_impacts.png", "Soft and very soft impacts at their best yield stress "
                     "(Fig. 3-18)"))]
    result["report"] = str(_report(out, result))
    (out / "landing.json").write_text(json.dumps(result, indent=1))
    return result


def _force_plots(runs: dict, path: pathlib.Path, title: str, dashed: tuple[str, ...] = ()) -> pathlib.Path:
    """Force / time and force / stroke of ``runs`` (label -> DropRun); the labels in ``dashed`` drawn dashed.

    Fixed margins rather than a layout engine: constrained layout drew every figure twice (half the study's
    plotting time)."""
    fig = Figure(figsize=(11, 4.2))
    fig.subplots_adjust(left=0.065, right=0.99, bottom=0.12, top=0.86, wspace=0.2)
    ax_t, ax_x = fig.subplots(1, 2)
    for label, r in runs.items():
        f = r.series["strut_force"] * 1e-3
        style = dict(lw=1.1, label=label, ls="--" if label in dashed else "-")
        ax_t.plot(r.t, f, **style)
        ax_x.plot(r.series["strut_displacement"] * 1e3, f, **style)
    ax_t.set(xlabel="time [s]", ylabel="strut force [kN]", title="(a) force / time")
    ax_x.set(xlabel="strut stroke [mm]", ylabel="strut force [kN]", title="(b) force / displacement")
    for ax in (ax_t, ax_x):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7.5)
    fig.suptitle(title)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=110)
    return path


def _impact(name: str) -> str:
    """``name``'s drop as run: mass and sink speed (the worst case's where ``IMPACTS`` leaves them)."""
    worst = DROP_PRESETS["i23"]
    i = IMPACTS.get(name, {})
    return f"{i.get('mass', worst['m_p']):g} kg, {i.get('sink', worst['V_sink']):g} m/s"


def _report(out: pathlib.Path, r: dict) -> pathlib.Path:
    g, s, vs = r["gap_sweep"], r["soft"], r["very_soft"]
    mr = strut_parameters("i23", "mr")
    pre = {**mr, **PRELIMINARY_VALVE}
    graph = load_scenario(GRAPH_SCENARIO)
    rows = [[f"gap of least peak force (preliminary valve d = {pre['valve_mean_diameter'] * 1e3:g} mm, l_t = "
             f"{(pre['valve_active_length'] + pre['valve_inactive_length']) * 1e3:g} mm, "
             f"{GAP_SWEEP_TAU_Y / 1e3:g} kPa; gaps {min(GAPS_MM):g}-{max(GAPS_MM):g} mm)",
             f"{g['best_gap_mm']:g} mm", "0.57 mm"],
            ["dP_max at that gap", f"{g['dP_max_mpa']:.2f} MPa", "12.2 MPa"],
            ["Q_max at that gap", f"{g['Q_max_m3s']:.2e} m^3/s", "2e-3 m^3/s"],
            [f"soft impact ({_impact('soft')}): best yield stress of {min(YIELDS_KPA):g}-{max(YIELDS_KPA):g} kPa",
             f"{s['best_yield_kpa']:g} kPa", "about 6 kPa"],
            [f"very soft impact ({_impact('very_soft')}): best yield stress", f"{vs['best_yield_kpa']:g} kPa",
             "0 kPa, at the control limit"],
            [f"MR worst case ({_impact('worst')}; optimised valve, gap {mr['valve_gap'] * 1e3:g} mm, "
             f"{MR_VALVES['i23'][2] / 1e3:g} kPa): peak force / stroke / efficiency",
             f"{r['mr_worst_case']['peak_force_N'] / 1e3:.1f} kN / {r['mr_worst_case']['max_stroke_m'] * 1e3:.0f} mm"
             f" / {r['mr_worst_case']['efficiency']:.2f}", "flatter force, higher efficiency than passive"],
            [f"passive (C_d {PASSIVE_CD:g}): peak force / stroke / efficiency",
             f"{r['passive']['peak_force_N'] / 1e3:.1f} kN / {r['passive']['max_stroke_m'] * 1e3:.0f} mm"
             f" / {r['passive']['efficiency']:.2f}", "-"]]
    bulk = [[f"{b['bulk_gpa']:g}", f"{b['peak_force_N'] / 1e3:.2f}", f"{b['max_stroke_m'] * 1e3:.1f}"]
            for b in r["bulk_modulus"]]
    check = r["radau_cross_check"]
    units = {"peak_force_N": ("peak force [kN]", 1e-3, ".3f"), "max_stroke_m": ("max stroke [mm]", 1e3, ".3f"),
             "efficiency": ("efficiency", 1.0, ".4f"), "dP_max_mpa": ("dP_max [MPa]", 1.0, ".3f"),
             "Q_max_m3s": ("Q_max [l/s]", 1e3, ".4f"), "duration_s": ("duration [ms]", 1e3, ".2f")}
    cross = [[label, f"{check['engine'][k] * scale:{fmt}}", f"{check['radau'][k] * scale:{fmt}}",
              f"{check['engine_vs_radau_pct'][k]:+.3f}"] for k, (label, scale, fmt) in units.items()]
    text = ["# I-23 MR landing gear study (thesis Sec. 3.6)", "",
            f"Every number below but the Radau column of the last table comes from {r['solvers']['engine']}, at "
            f"h = {r['engine_h'] * 1e6:g} us: the exchange step of the {graph.mode} ROS graph of the worst case "
            f"(scenario {graph.name}: {param(graph, 'drop_test', 'm_p'):g} kg at "
            f"{param(graph, 'drop_test', 'V_sink'):g} m/s, {param(graph, 'strut_controller', 'tau_y') / 1e3:g} kPa), "
            "which gives this engine run's numbers to rounding.  A drop ends at lift-off or, if the strut tops out "
            "first or the tyre stays on the ground, where the drop mass stops descending (the end of the impact "
            "stroke).", "",
            markdown_table(["quantity", "ours", "thesis"], rows), "",
            f"## Bulk modulus (Fig. 3-17; nominal {mr['beta'] / 1e9:g} GPa)", "",
            markdown_table(["beta [GPa]", "peak force [kN]", "max stroke [mm]"], bulk), "",
            "A lower bulk modulus softens the fluid column: less damping force, more stroke, as the thesis finds.",
            "", "## Cross-check: the worst case by the monolithic Radau reference", "",
            f"Solved by {r['solvers'][r['solver_of']['radau_cross_check']]}, beside the engine's worst case:", "",
            markdown_table(["quantity", "engine", "Radau", "engine - Radau [%]"], cross), "",
            "## Plots", ""] + [f"![{pathlib.Path(p).name}]({pathlib.Path(p).name})" for p in r["plots"]]
    path = out / "report.md"
    path.write_text("\n".join(text) + "\n")
    return path
