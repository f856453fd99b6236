"""``mrs study quarter-car``: the quarter-car study of thesis Sec. 5.6 (Table 5-4, Figs. 5-13 to 5-15).

Roads motorway, principal and minor (Table 5-3).  Sweeps, each one vectorised batch: passive
C_p = 1-5 kNs/m; MR linearised modified skyhook D_MRm = 3 kNs/m with alpha = 0-1; on/off skyhook
with I_max swept at alpha = 0; fully active and ideal semi-active modified skyhook at 3 kNs/m with
alpha = 0-1.  Operating points are chosen on the motorway as in Table 5-4: the least RMS body
acceleration whose RMS tyre force and working space stay within ``TOLERANCE`` of the passive
C_p = 2 kNs/m system (the tolerance is widened in 5 % steps if nothing qualifies); improvements
are against that passive system (> 0: better).
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from mr_analysis import study_plots
from mr_analysis.spectra import psd
from mr_bringup.progress import Progress
from mr_bringup.scenario import Scenario, load_scenario
from mr_studies.common import (
    Sweep,
    gain_text,
    grid_text,
    histories,
    markdown_table,
    param,
    pick,
    run_sweep,
    same_or_each,
    with_improvements,
)

ROADS = ("motorway", "principal", "minor")
SELECT_ON = "motorway"  # the road on which the operating points are chosen (Table 5-4)
KEYS = {"rms_body_acc": "rms_body_acc", "rms_tyre_force": "rms_tyre_force", "rms_travel": "rms_travel"}
IMPROVEMENTS = {"cba": "rms_body_acc", "wcf": "rms_tyre_force", "sws": "rms_travel"}
ALPHAS = tuple(np.round(np.linspace(0.0, 1.0, 11), 2))
TOLERANCE = 0.05
TOLERANCE_STEP = 0.05  # the tolerance is widened by this until some gain qualifies
PASSIVE_REFERENCE = 2000.0
PSD_ONOFF_I_MAX = 0.06  # Fig. 5-13(d)
SWEEPS = (
    Sweep("passive", "quarter_car_passive", "damper", "C_p", tuple(np.linspace(1000.0, 5000.0, 9)),
          "C_p [kNs/m]", 1e-3),
    Sweep("linearised_modified_skyhook", "quarter_car_linearised_modified_skyhook", "controller", "alpha", ALPHAS,
          "alpha"),
    Sweep("onoff_skyhook", "quarter_car_onoff", "controller", "I_max", tuple(np.round(np.geomspace(0.01, 1.0, 12), 4)),
          "I_max [A]"),
    Sweep("fully_active_modified_skyhook", "quarter_car_fully_active_modified_skyhook", "controller", "alpha", ALPHAS,
          "alpha"),
    Sweep("ideal_semiactive_modified_skyhook", "quarter_car_ideal_semiactive_modified_skyhook", "controller", "alpha",
          ALPHAS, "alpha"),
)
LABELS = {"passive": "passive", "linearised_modified_skyhook": "MR linearised modified skyhook",
          "onoff_skyhook": "on/off skyhook", "fully_active_modified_skyhook": "fully active modified skyhook",
          "ideal_semiactive_modified_skyhook": "ideal semi-active modified skyhook"}
THESIS_OPS = {"passive": "C_p = 2 kNs/m", "linearised_modified_skyhook": "D_MRm = 3 kNs/m, alpha = 0.25",
              "onoff_skyhook": "I_max = 0.08 A, alpha = 0", "fully_active_modified_skyhook": "3 kNs/m, alpha = 0.6",
              "ideal_semiactive_modified_skyhook": "3 kNs/m, alpha = 0.6"}
#: controller parameters a strategy's sweep holds at its scenario's value (shown with the operating point)
HELD = {"linearised_modified_skyhook": ("D",), "onoff_skyhook": ("alpha",), "fully_active_modified_skyhook": ("D",),
        "ideal_semiactive_modified_skyhook": ("D",)}
HELD_TEXT = {"D": lambda v: f"D = {v / 1e3:g} kNs/m", "alpha": lambda v: f"alpha = {v:g}"}


def choose_operating_point(metrics: dict, reference: dict, tolerance: float = TOLERANCE) -> int:
    """Index of least RMS body acceleration with tyre force and travel within tolerance of the reference."""
    acc = metrics["rms_body_acc"]
    tol = tolerance
    while True:
        ok = (metrics["rms_tyre_force"] <= (1 + tol) * reference["rms_tyre_force"]) & (
            metrics["rms_travel"] <= (1 + tol) * reference["rms_travel"])
        if ok.any():
            return int(np.flatnonzero(ok)[np.argmin(acc[ok])])
        tol += TOLERANCE_STEP


def run(out: pathlib.Path, duration: float | None = None, show_progress: bool = True) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    progress = Progress(len(ROADS) * len(SWEEPS) + 1, "study quarter-car") if show_progress else None
    scenarios = {sw.strategy: load_scenario(sw.scenario, duration=duration) for sw in SWEEPS}
    sweeps = {road: {sw.strategy: run_sweep(sw, duration, {"road": {"profile": road}}, progress,
                                            scenario=scenarios[sw.strategy]) for sw in SWEEPS}
              for road in ROADS}
    ref_index = SWEEPS[0].values.index(PASSIVE_REFERENCE)
    select_ref = pick(sweeps[SELECT_ON]["passive"], ref_index, KEYS)
    ops = {"passive": ref_index}
    for sw in SWEEPS[1:]:
        ops[sw.strategy] = choose_operating_point(sweeps[SELECT_ON][sw.strategy], select_ref)
    result = {"operating_points": {sw.strategy: {"param": sw.param, "gain": float(sw.values[ops[sw.strategy]])}
                                   for sw in SWEEPS}, "roads": {}}
    for road in ROADS:
        ref = pick(sweeps[road]["passive"], ref_index, KEYS)
        result["roads"][road] = {sw.strategy: with_improvements(pick(sweeps[road][sw.strategy], ops[sw.strategy], KEYS),
                                                                ref, IMPROVEMENTS) for sw in SWEEPS}
    result["sweeps"] = {road: {sw.strategy: {"gains": list(sw.values), **{k: sweeps[road][sw.strategy][k].tolist()
                                                                             for k in KEYS}} for sw in SWEEPS}
                        for road in ROADS}
    result["plots"] = [str(p) for p in _plots(out, sweeps, result, duration, progress)]
    result["report"] = str(_report(out, result, scenarios))
    (out / "quarter_car.json").write_text(json.dumps(result, indent=1))
    return result


def _plots(out, sweeps, result, duration, progress):
    mw = sweeps[SELECT_ON]
    points = result["roads"][SELECT_ON]
    reference = gain_text(SWEEPS[0], result["operating_points"]["passive"]["gain"])

    def curves(y_key):
        return {LABELS[sw.strategy]: (np.asarray(mw[sw.strategy]["rms_travel"]) * 1e3, mw[sw.strategy][y_key],
                                      np.asarray(sw.values) * sw.scale, sw.label) for sw in SWEEPS}
    conflict = study_plots.conflict_diagrams([
        study_plots.ConflictPanel(curves=curves(key), x_label="RMS working space [mm]", y_label=label, title=title,
                                  operating_points={LABELS[s]: (v["rms_travel"] * 1e3, v[key])
                                                    for s, v in points.items()})
        for key, label, title in (("rms_body_acc", "RMS body acceleration [m/s$^2$]", "(a) car body acceleration"),
                                  ("rms_tyre_force", "RMS dynamic tyre force [N]", "(b) wheel contact force"))],
        out / "fig_5_14_conflict_motorway.png", title=f"Quarter car on the {SELECT_ON}: conflict diagrams")
    table = {road: {LABELS[s]: {"body acceleration": v["cba_improvement_pct"],
                                "wheel contact force": v["wcf_improvement_pct"],
                                "working space": v["sws_improvement_pct"]}
                    for s, v in result["roads"][road].items() if s != "passive"} for road in ROADS}
    bars = study_plots.improvement_bars(table, out / "fig_5_15_improvement.png",
                                        f"Quarter car: improvement over passive {reference}")
    return [conflict, bars, _tyre_force_psds(out, duration, progress)]


def _tyre_force_psds(out, duration, progress) -> pathlib.Path:
    """Fig. 5-13: PSDs of the wheel contact force on the motorway."""
    profiles = {}

    def spectra(name, swept, values, label, **controller):
        sc = load_scenario(name, duration=duration)
        profiles[name] = param(sc, "road", "profile")
        if controller:
            sc = sc.with_params("controller", **controller)
        hist = histories(sc, "damper" if swept == "C_p" else "controller", swept, values, ["plant/tyre_force"])
        start = int(round(sc.skip_s / sc.h))
        return {label(v): psd(hist["plant/tyre_force"][start:, i], sc.h) for i, v in enumerate(values)}

    passive = spectra("quarter_car_passive", "C_p", [PASSIVE_REFERENCE],
                      lambda v: f"passive {gain_text(SWEEPS[0], v)}")
    alphas = [0.0, 0.25, 0.5, 1.0]
    panels = {
        "(a) MR linearised modified skyhook": {**passive, **spectra(
            "quarter_car_linearised_modified_skyhook", "alpha", alphas, lambda a: f"alpha = {a:g}")},
        "(b) fully active modified skyhook": {**passive, **spectra(
            "quarter_car_fully_active_modified_skyhook", "alpha", alphas, lambda a: f"alpha = {a:g}")},
        "(c) ideal semi-active modified skyhook": {**passive, **spectra(
            "quarter_car_ideal_semiactive_modified_skyhook", "alpha", alphas, lambda a: f"alpha = {a:g}")},
        f"(d) on/off skyhook, I_max = {PSD_ONOFF_I_MAX:g} A": {**passive, **spectra(
            "quarter_car_onoff", "alpha", alphas, lambda a: f"alpha = {a:g}", I_max=PSD_ONOFF_I_MAX)},
    }
    if progress:
        progress.advance()
    return study_plots.psd_overlay(panels, out / "fig_5_13_tyre_force_psd.png",
                                   "PSD of wheel contact force [N$^2$/Hz]",
                                   f"Quarter car on the {same_or_each(profiles)}")


def _report(out: pathlib.Path, result: dict, scenarios: dict[str, Scenario]) -> pathlib.Path:
    ops = result["operating_points"]
    reference = gain_text(SWEEPS[0], ops["passive"]["gain"])
    rows = [[LABELS[sw.strategy], f"{sw.scenario} ({sw.node}.{sw.param})", grid_text(sw),
             ", ".join([*(HELD_TEXT[k](param(scenarios[sw.strategy], "controller", k))
                          for k in HELD.get(sw.strategy, ())), gain_text(sw, ops[sw.strategy]["gain"])]),
             THESIS_OPS[sw.strategy]] for sw in SWEEPS]

    def each(get, fmt):
        return same_or_each({sc.name: get(sc) for sc in scenarios.values()}, fmt)
    units = {"M_c": ("kg", 1.0), "M_w": ("kg", 1.0), "K": ("kN/m", 1e-3), "K_w": ("kN/m", 1e-3), "C_w": ("Ns/m", 1.0)}
    plant = ", ".join(f"{k} = " + each(lambda sc, k=k: param(sc, "plant", k), lambda v, u=u, f=f: f"{v * f:g} {u}")
                      for k, (u, f) in units.items())
    text = ["# Quarter-car study (thesis Sec. 5.6)", "",
            f"Quarter car of Table 5-2 ({plant}) on the Table 5-3 roads {', '.join(ROADS)}; exchange step h = "
            f"{each(lambda sc: sc.h, lambda h: f'{h * 1e3:g} ms')}, {each(lambda sc: sc.duration, '{:g} s'.format)} "
            f"per run of which the first {each(lambda sc: sc.skip_s, '{:g} s'.format)} are skipped; every sweep one "
            f"batch on the offline engine; operating points chosen on the {SELECT_ON} (least RMS body acceleration "
            f"with tyre force and working space within {TOLERANCE:.0%} of passive {reference}, widened in "
            f"{TOLERANCE_STEP:.0%} steps if nothing qualifies), held for all roads.", "",
            "## Operating points (Table 5-4)", "",
            markdown_table(["strategy", "scenario (swept parameter)", "swept", "ours", "thesis"], rows), "",
            f"## Improvement over passive {reference} (Fig. 5-15), %", ""]
    for road, rows_ in result["roads"].items():
        text += [f"### {road}", "", markdown_table(
            ["strategy", "RMS body acc [m/s^2]", "RMS tyre force [N]", "RMS travel [mm]", "CBA", "WCF", "SWS"],
            [[LABELS[s], v["rms_body_acc"], v["rms_tyre_force"], v["rms_travel"] * 1e3, v["cba_improvement_pct"],
              v["wcf_improvement_pct"], v["sws_improvement_pct"]] for s, v in rows_.items()]), ""]
    mw = result["roads"][SELECT_ON]
    text += ["## Plots", ""] + [f"![{pathlib.Path(p).name}]({pathlib.Path(p).name})" for p in result["plots"]]
    text += ["", "## Against the thesis", "",
             "Thesis (Sec. 5.6.4, motorway): MR linearised modified skyhook 10 % better body acceleration at similar "
             "wheel contact force and 9 % better working space; on/off 3 % better body acceleration, 4 % worse "
             "wheel contact force, 13 % better working space; the linearised operating point insensitive to the "
             "road, on/off working space deteriorating as roads get rougher; fully active and ideal semi-active "
             "better in at least two of three indicators. "
             f"Ours ({SELECT_ON}): linearised {mw['linearised_modified_skyhook']['cba_improvement_pct']:.0f} / "
             f"{mw['linearised_modified_skyhook']['wcf_improvement_pct']:.0f} / "
             f"{mw['linearised_modified_skyhook']['sws_improvement_pct']:.0f} %, on/off "
             f"{mw['onoff_skyhook']['cba_improvement_pct']:.0f} / {mw['onoff_skyhook']['wcf_improvement_pct']:.0f} / "
             f"{mw['onoff_skyhook']['sws_improvement_pct']:.0f} % (CBA / WCF / SWS). "
             "Our MR damper is not the thesis' (its parameters are not published; see docs/damper_model.md): its "
             "off-state damping and force per ampere set the on/off optimum and the floor of the linearised "
             "system in the 3-9 Hz range, where the thesis too sees the ideal systems pull ahead."]
    path = out / "report.md"
    path.write_text("\n".join(text) + "\n")
    return path
