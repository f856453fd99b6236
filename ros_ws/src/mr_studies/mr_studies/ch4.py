"""``mrs study ch4``: the Ch. 4 prototype MR strut on the virtual test machine, its model updated from bags.

1. The Ch. 4 test programme (:mod:`mr_studies.ch4_programmes`: quasi-steady velocity steps at 0-2 A, the bulk
   modulus steps, the stationary increments, the sines, the current steps) runs on the offline engine with the
   "true" parameters, the values Ch. 4 identified (mu 0.14 Pa s, 43 kPa at 1 A, beta 0.3 GPa, v_a0 66 cm^3,
   m 1.33, tau 1.8 ms), and each test is recorded as a rosbag2 bag, as ``mrs sim`` records it (the lockstep ROS
   graph of every programme gives the same numbers, tests/test_ch4.py).  With ``noise`` the pressures are
   recorded through the thesis' instruments (:mod:`mr_analysis.instruments`: the 0-207 bar gauge transducers of
   Sec. 4.1 on the 16-bit A/D of Sec. 4.3), with the seed ``seed``.
2. The six parameters are identified from those bags (``mrs identify strut``'s code,
   :mod:`mr_damper_model.strut_identify_tool`), starting from the thesis' first guesses, the "initial model"
   (0.1 Pa s, 16 kPa, 1.7 GPa, 60 cm^3, 1.1, no lag).
3. Report: initial model, identified model and truth beside the thesis' values; the figures of Ch. 4 (4-7, 4-10,
   4-11, 4-13 to 4-16) with the recorded "measurement", the initial and the identified model; the quasi-steady
   control ratio ``dP(I) / dP(0 A)`` against velocity (Sec. 4.6); the time constants of the current steps
   (Sec. 4.5.4): "field", the 63 % time of the yield stress, and "overall", the 63 % time of the valve's pressure
   drop ``P_2 - P_1``, which includes the fluid's compressibility (thesis: 1.8 and 2.5 ms; the drop rather than
   ``P_2`` alone, whose gas-spring rise during the compression would count as a slower response).
4. With ``coverage`` seeds, the noisy identification is repeated with seeds 1..N and the share of the 95 %
   intervals that hold the truth is reported per parameter (a calibrated estimator covers about 95 %).
"""

from __future__ import annotations

import json
import pathlib
import shutil

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mr_analysis import instruments
from mr_analysis.bags import BagWriter
from mr_bringup.progress import Progress
from mr_damper_model import strut_identify_tool as ident
from mr_sim.engine import simulate
from mr_studies.ch4_programmes import Programme, programmes, quasi_steady_drop, quick_programmes
from mr_studies.common import markdown_table

#: The seed of the documented noisy identification.
NOISE_SEED = 7
#: Topics of a recorded test, and the instrument of each pressure.
RECORDED = ("landing/strut_displacement", "landing/strut_velocity", "landing/current_cmd", "landing/strut_force",
            "landing/yield_stress_cmd", "landing/pressure_fluid", "landing/pressure_gas")
CHANNELS = {"landing/pressure_fluid": instruments.PRESSURE_ABSOLUTE,
            "landing/pressure_gas": instruments.PRESSURE_ABSOLUTE}
#: The truth the virtual machine's strut has: Ch. 4's identified values and the scenarios' 7.5 bar charge.
TRUTH = {**ident.THESIS_MODEL, ident.CHARGE: ident.PARAMETERS[ident.CHARGE].identified}


def run_programmes(progs: list[Programme], progress=None) -> dict[str, dict]:
    """Run each programme with the truth on the offline engine: ``{name: {"series": {topic: (N,)}, "h"}}``."""
    runs = {}
    for prog in progs:
        res = simulate(prog.load())
        runs[prog.name] = {"series": {t: np.ravel(res.series[t]) for t in RECORDED}, "h": res.h}
        if progress:
            progress.advance()
    return runs


def record(runs: dict[str, dict], out: pathlib.Path, noise: bool, seed: int) -> dict[str, dict]:
    """Write each run as a bag under ``out`` (replacing what an earlier run left there; through the instruments
    with ``noise``, from ``seed``): the runs with their ``"bag"`` and the ``"series"`` as recorded."""
    rng = np.random.default_rng(seed)
    shutil.rmtree(out, ignore_errors=True)                 # the study's own bags of an earlier run
    recorded = {}
    for name, run in runs.items():
        series = dict(run["series"])
        if noise:
            series.update(instruments.measure_all({t: series[t] for t in CHANNELS}, CHANNELS, rng))
        with BagWriter(out / name) as writer:
            writer.write_series(series, run["h"], {})
        recorded[name] = {**run, "series": series, "bag": out / name}
    return recorded


def identify(progs: list[Programme], runs: dict, names=ident.DEFAULT_PARAMS, progress=None) -> dict:
    """The identification from the recorded bags, from the initial model."""
    tests = [ident.load_test(runs[p.name]["bag"], isothermal=p.isothermal) for p in progs]
    return ident.identify_tests(tests, names, ident.INITIAL_MODEL, progress)


def run(out: pathlib.Path, duration: float | None = None, show_progress: bool = True, noise: bool = False,
        seed: int = NOISE_SEED, coverage: int = 0, quick: bool = False, progs: list[Programme] | None = None) -> dict:
    """The study (module docstring); ``duration`` is accepted for the common interface (the programmes set
    their own); ``quick`` runs :func:`quick_programmes`, ``progs`` any other programme."""
    if coverage < 0:
        raise ValueError(f"--coverage {coverage}: the number of seeds must be >= 0")
    out.mkdir(parents=True, exist_ok=True)
    progs = progs or (quick_programmes() if quick else programmes())
    progress = Progress(len(progs) + FIT_UNITS * (1 + coverage) + 1, "study ch4") if show_progress else None
    truth = run_programmes(progs, progress)
    runs = record(truth, out / "bags", noise, seed)
    ticker = _FitProgress(progress)
    fit = identify(progs, runs, progress=ticker)
    ticker.done()
    identified = {n: p["value"] for n, p in fit["parameters"].items()}
    result = {
        "identified": {n: {"value": identified[n], "ci95": fit["parameters"][n]["ci95"],
                           "stderr": fit["parameters"][n]["stderr"], "truth": TRUTH[n],
                           "thesis": ident.PARAMETERS[n].identified,
                           "initial": ident.INITIAL_MODEL.get(n, fit["start"].get(n)),
                           "unit": ident.PARAMETERS[n].unit, "source": ident.PARAMETERS[n].source}
                       for n in identified},
        "fit": {k: fit[k] for k in ("residual_rms", "n_residuals", "evaluations", "success", "message")},
        "noise": {"enabled": noise, "seed": seed if noise else None,
                  "pressure": _channel(CHANNELS["landing/pressure_fluid"]) if noise else None},
        "tests": [{"name": p.name, "kind": p.kind, "h": p.h, "duration_s": p.duration, "bag": str(runs[p.name]["bag"]),
                   "residual_rms_pa": fit["tests"][p.name]} for p in progs],
    }
    models = {"initial model": ident.INITIAL_MODEL, "identified": {**TRUTH, **identified},
              "identified, ideal response (tau = 0)": {**TRUTH, **identified, "tau": 0.0}}
    sims = {}
    for p in progs:
        test = ident.load_test(runs[p.name]["bag"], p.isothermal)
        labels = list(models) if p.kind == "current_step" else list(models)[:2]   # Fig. 4-16's ideal response
        sims[p.name] = {label: ident.simulate(test, [models[label]]) for label in labels}
    result["time_constant_ms"] = time_constants(progs, truth)
    result["quasi_steady"] = quasi_steady(progs, runs, sims)
    result["plots"] = [str(p) for p in figures(progs, runs, sims, result, out)]
    if coverage:
        result["coverage"] = coverage_run(progs, truth, out, coverage, progress)
    result["report"] = str(_report(out, result))
    (out / "ch4.json").write_text(json.dumps(result, indent=1))
    if progress:
        progress.advance()
    return result


def _channel(instrument: instruments.Instrument) -> dict:
    """An instrument as JSON: range, bits, LSB and noise (SI)."""
    return {"name": instrument.name, "range": [instrument.lo, instrument.hi], "bits": instrument.bits,
            "lsb": instrument.lsb, "noise_rms": instrument.noise_rms, "unit": instrument.unit,
            "description": instrument.description}


class _FitProgress:
    """Progress of one fit on the study's bar: a unit per simulated parameter set, up to :data:`FIT_UNITS` (a fit
    from the initial model takes 60-80); :meth:`done` books what is left."""

    def __init__(self, progress) -> None:
        self.progress, self.used = progress, 0

    def __call__(self, sets: int) -> None:
        step = min(sets, FIT_UNITS - self.used)
        self.used += step
        if self.progress and step > 0:
            self.progress.advance(step)

    def done(self) -> None:
        self(FIT_UNITS)


#: Progress units of one identification (module :class:`_FitProgress`).
FIT_UNITS = 80


def time_constants(progs: list[Programme], runs: dict) -> dict:
    """Sec. 4.5.4: per current step, the 63 % times (ms) of the yield stress ("field") and of ``P_2 - P_1``
    ("overall", with the compressibility), measured from the step of the current."""
    out = {}
    for prog in (p for p in progs if p.kind == "current_step"):
        s, h = runs[prog.name]["series"], runs[prog.name]["h"]
        t = h * np.arange(s["landing/current_cmd"].size)
        t0 = prog.machine["t_switch"]
        out[prog.name] = {"field": rise_time(t, s["landing/yield_stress_cmd"], t0) * 1e3,
                          "overall": rise_time(t, s["landing/pressure_fluid"] - s["landing/pressure_gas"], t0) * 1e3}
    if out:
        out["field"] = float(np.mean([v["field"] for v in out.values()]))
        out["overall"] = float(np.mean([v["overall"] for k, v in out.items() if isinstance(v, dict)]))
    return out


def rise_time(t: np.ndarray, y: np.ndarray, t0: float, settle: float = 0.05) -> float:
    """Time (s) from ``t0`` until ``y`` has covered 63.2 % (1 - 1/e) of its change from ``y(t0)`` to its value
    ``settle`` s later (linear interpolation between samples)."""
    before = np.interp(t0, t, y)
    after = np.interp(t0 + settle, t, y)
    level = before + (1.0 - np.exp(-1.0)) * (after - before)
    k = np.flatnonzero((t > t0) & ((y - level) * np.sign(after - before) >= 0.0))[0]
    return float(t[k - 1] + (level - y[k - 1]) / (y[k] - y[k - 1]) * (t[k] - t[k - 1]) - t0)


def quasi_steady(progs: list[Programme], runs: dict, sims: dict) -> dict:
    """The quasi-steady pressure drops (bar) of the measurement and of both models, and the control ratio
    ``dP(I) / dP(0 A)`` of the measurement against velocity (Sec. 4.6)."""
    table: dict[str, dict[str, dict[str, float]]] = {}
    for prog in (p for p in progs if p.kind == "quasi_steady"):
        s, h = runs[prog.name]["series"], runs[prog.name]["h"]
        t = h * np.arange(s["landing/pressure_fluid"].size)
        v, i = f"{prog.machine['velocity']:g}", f"{prog.machine['current']:g}"
        row = {"measured": quasi_steady_drop(prog, t, s["landing/pressure_fluid"], s["landing/pressure_gas"]) / 1e5}
        for label, sim in sims[prog.name].items():
            row[label] = quasi_steady_drop(prog, t, sim["fluid"][:, 0], sim["gas"][:, 0]) / 1e5
        table.setdefault(i, {})[v] = row
    ratio = {i: {v: table[i][v]["measured"] / table["0"][v]["measured"] for v in table[i]}
             for i in table if i != "0" and "0" in table}
    return {"drop_bar": table, "control_ratio": ratio}


def figures(progs: list[Programme], runs: dict, sims: dict, result: dict, out: pathlib.Path) -> list[pathlib.Path]:
    """The Ch. 4 figures, each with the recorded measurement, the initial and the identified model."""
    by_kind: dict[str, list[Programme]] = {}
    for p in progs:
        by_kind.setdefault(p.kind, []).append(p)
    paths = []
    if "quasi_steady" in by_kind:
        paths.append(_quasi_steady_figure(result["quasi_steady"]["drop_bar"], out / "fig_4_7_quasi_steady.png"))
    specs = (("velocity_step", "fig_4_10_bulk_modulus.png", "time", "fluid", "Velocity step 0 -> 0.1 m/s (Fig. 4-10)"),
             ("stationary", "fig_4_11a_stationary.png", "stroke", "gas", "Stationary increments, m = 1 (Fig. 4-11(a))"),
             ("sine", "fig_4_11b_4_13_4_14_sines.png", "stroke", "fluid", "Full sines: P_2 against stroke "
              "(Figs. 4-11(b), 4-13, 4-14)"),
             ("half_sine", "fig_4_15_half_sine.png", "rate", "drop", "Half sine 25 mm / 3 Hz: P_2 - P_1 against "
              "velocity (Fig. 4-15)"),
             ("current_step", "fig_4_16_current_steps.png", "time", "drop", "Current steps at 0.1 m/s "
              "(Fig. 4-16, Eq. 4-2)"))
    for kind, name, x_axis, y_axis, title in specs:
        if kind in by_kind:
            paths.append(_overlay_figure(by_kind[kind], runs, sims, x_axis, y_axis, title, out / name))
    return paths


def _axis_values(series: dict, h: float, axis: str) -> tuple[np.ndarray, str]:
    if axis == "time":
        return h * np.arange(series["landing/strut_displacement"].size), "time [s]"
    if axis == "stroke":
        return series["landing/strut_displacement"] * 1e3, "stroke [mm]"
    return series["landing/strut_velocity"], "stroke rate [m/s]"


def _pressure(kind: str, fluid: np.ndarray, gas: np.ndarray) -> np.ndarray:
    return {"fluid": fluid, "gas": gas, "drop": fluid - gas}[kind] / 1e5


def _overlay_figure(progs, runs, sims, x_axis, y_axis, title, path) -> pathlib.Path:
    fig = Figure(figsize=(5.2 * len(progs), 4.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(progs)))
    label = {"fluid": "P_2 (non-gas side) [bar]", "gas": "P_1 (gas side) [bar]", "drop": "P_2 - P_1 [bar]"}[y_axis]
    for ax, prog in zip(axes, progs):
        s, h = runs[prog.name]["series"], runs[prog.name]["h"]
        x, x_label = _axis_values(s, h, x_axis)
        ax.plot(x, _pressure(y_axis, s["landing/pressure_fluid"], s["landing/pressure_gas"]), ".", ms=1.5,
                color="0.3", label="measured (virtual machine)")
        for (model, sim), style in zip(sims[prog.name].items(), (":", "-", "--")):
            ax.plot(x, _pressure(y_axis, sim["fluid"][:, 0], sim["gas"][:, 0]), style, lw=1.2, label=model)
        ax.set(xlabel=x_label, ylabel=label, title=prog.name)
        if prog.kind == "current_step":                      # the transient of Fig. 4-16
            t0 = prog.machine["t_switch"]
            ax.set_xlim(t0 - 0.004, t0 + 0.016)
    return _save(fig, axes, title, path)


def _save(fig: Figure, axes, title: str | None, path: pathlib.Path) -> pathlib.Path:
    """Grid and legend on every axis, the title, and the PNG at ``path``."""
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6.5)
    if title:
        fig.suptitle(title)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=110)
    return path


def _quasi_steady_figure(table: dict, path: pathlib.Path) -> pathlib.Path:
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax, ax_r = fig.subplots(1, 2)
    for k, (current, rows) in enumerate(table.items()):
        v = [float(s) for s in rows]
        colour = f"C{k}"
        ax.plot(v, [r["measured"] for r in rows.values()], "o", color=colour, label=f"{current} A measured")
        ax.plot(v, [r["initial model"] for r in rows.values()], ":", color=colour, label=f"{current} A initial model")
        ax.plot(v, [r["identified"] for r in rows.values()], "-", color=colour, label=f"{current} A identified")
        if current != "0" and "0" in table:
            ax_r.plot(v, [r["measured"] / table["0"][s]["measured"] for s, r in rows.items()], "o-", color=colour,
                      label=f"{current} A / 0 A")
    ax.set(xlabel="velocity [m/s]", ylabel="quasi-steady P_2 - P_1 [bar]", title="(a) valve function (Fig. 4-7)")
    ax_r.set(xlabel="velocity [m/s]", ylabel="control ratio dP(I) / dP(0 A)", title="(b) control ratio (Sec. 4.6)")
    return _save(fig, (ax, ax_r), None, path)


def coverage_run(progs: list[Programme], truth: dict, out: pathlib.Path, seeds: int, progress=None) -> dict:
    """The share of noisy identifications (the runs ``truth`` recorded with seeds 1..``seeds``) whose 95 % interval
    holds the truth, per parameter, and the largest |estimate - truth| / stderr."""
    hits = {n: 0 for n in ident.DEFAULT_PARAMS}
    worst = {n: 0.0 for n in ident.DEFAULT_PARAMS}
    for seed in range(1, seeds + 1):
        ticker = _FitProgress(progress)
        fit = identify(progs, record(truth, out / f"coverage_seed_{seed}", True, seed), progress=ticker)
        ticker.done()
        for n, p in fit["parameters"].items():
            lo, hi = p["ci95"]
            hits[n] += int(lo <= TRUTH[n] <= hi)
            worst[n] = max(worst[n], abs(p["value"] - TRUTH[n]) / p["stderr"])
    return {"seeds": seeds, "covered_pct": {n: 100.0 * hits[n] / seeds for n in hits}, "max_abs_z": worst}


def _report(out: pathlib.Path, r: dict) -> pathlib.Path:
    rows = []
    for n, p in r["identified"].items():
        lo, hi = p["ci95"]
        rows.append([n, p["unit"], f"{p['initial']:.4g}", f"{p['value']:.5g}", f"[{lo:.5g}, {hi:.5g}]",
                     f"{p['truth']:.4g}", f"{p['thesis']:.4g}", p["source"]])
    lines = ["# Chapter 4: the prototype MR strut on the virtual test machine, identified from its bags", "",
             f"Tests: {len(r['tests'])} ({', '.join(sorted({t['kind'] for t in r['tests']}))}); measurement noise: "
             f"{'on, seed ' + str(r['noise']['seed']) if r['noise']['enabled'] else 'off'}.  Fit: residual RMS "
             f"{r['fit']['residual_rms']:.4g} Pa over {r['fit']['n_residuals']} samples, "
             f"{r['fit']['evaluations']} simulated parameter sets.", "",
             markdown_table(["parameter", "unit", "initial model", "identified", "95 % interval", "truth",
                             "thesis (Ch. 4)", "from"], rows), ""]
    tc = r["time_constant_ms"]
    if tc:
        lines += [f"Time constants of the current steps (Sec. 4.5.4): field {tc['field']:.2f} ms (thesis 1.8), "
                  f"overall {tc['overall']:.2f} ms (thesis 2.5; includes the fluid's compressibility).", ""]
    qs = r["quasi_steady"]
    if qs["control_ratio"]:
        speeds = list(next(iter(qs["control_ratio"].values())))
        lines += ["Quasi-steady control ratio dP(I) / dP(0 A) against velocity (Sec. 4.6):", "",
                  markdown_table(["current"] + [f"{v} m/s" for v in speeds],
                                 [[f"{i} A"] + [f"{row[v]:.2f}" for v in speeds]
                                  for i, row in qs["control_ratio"].items()]), ""]
    if "coverage" in r:
        c = r["coverage"]
        lines += [f"Coverage of the 95 % intervals over {c['seeds']} noise seeds: "
                  + ", ".join(f"{n} {v:.0f} %" for n, v in c["covered_pct"].items()), ""]
    lines += ["Figures: " + ", ".join(pathlib.Path(p).name for p in r["plots"]), ""]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path

