"""``mrs study estimation``: what estimating the states costs each quarter-car strategy (issue 19).

Every controller of the thesis reads the plant's true body, wheel and damper velocities; a car measures a body
acceleration and a suspension travel.  Here each quarter-car strategy runs at its operating point (the shipped
scenario of Table 5-4: :data:`STRATEGIES`) twice over the Table 5-3 motorway at 70 mph:

* **true**: on the plant's velocities (the thesis' setting);
* **estimated**: on the state estimator's (``<scenario>_kalman``: the ``sensors`` node's ADXL355-like
  accelerometer and travel sensor, the ``estimator`` node, the controller's inputs remapped to
  ``estimator/*``), once per estimator (:data:`ESTIMATORS`): the quarter-car Kalman filter with the damper force
  as known input, and the ECU's usual filtered integration.

For each: the metrics (RMS body acceleration, tyre force, working space, their improvement over the passive
damper, ``cba``/``wcf``/``sws``), ``cba_loss_pts`` (the comfort improvement in points that estimation costs:
true minus estimated; > 0: the estimate costs comfort), and the estimation error of each velocity: its RMS as %
of the true signal's RMS, and its phase lag at the body and wheel-hop modes (from the cross spectrum of truth
and estimate, ``lag = -arg(S_te / S_tt)``; > 0: the estimate lags).  The same error figures on the passive
quarter car (``quarter_car_passive_kalman``, where the estimate does not act on the plant) characterise the
estimators themselves (``estimators``).  A sweep of the sensors' noise densities (accelerometer and travel
together, times :data:`NOISE_FACTORS`, one vectorised batch per run; the Kalman filter's measurement noise scaled
with them) shows how the cost grows with worse sensors.

All runs use the scenarios' road record (seed 1); the metrics skip the scenarios' start-up (``skip_s`` 2 s), the
estimation errors the estimators' own (:data:`SETTLE_S`).
"""

from __future__ import annotations

import json
import pathlib
from dataclasses import replace

import numpy as np

from mr_analysis import study_plots
from mr_analysis.spectra import phase_lag_deg
from mr_bringup.progress import Progress
from mr_bringup.scenario import Scenario, load_scenario
from mr_sim.engine import simulate
from mr_studies.common import markdown_table, param, plant_modes, with_improvements

#: strategy -> its scenario at the Table 5-4 operating point (true states); ``<scenario>_kalman`` on estimates
STRATEGIES = {"onoff_skyhook": "quarter_car_onoff",
              "linearised_modified_skyhook": "quarter_car_linearised_modified_skyhook",
              "ideal_semiactive_modified_skyhook": "quarter_car_ideal_semiactive_modified_skyhook",
              "fully_active_modified_skyhook": "quarter_car_fully_active_modified_skyhook"}
LABELS = {"onoff_skyhook": "on/off skyhook", "linearised_modified_skyhook": "MR linearised mod. skyhook",
          "ideal_semiactive_modified_skyhook": "ideal semi-active mod. skyhook",
          "fully_active_modified_skyhook": "fully active mod. skyhook"}
MR_STRATEGIES = ("onoff_skyhook", "linearised_modified_skyhook")  # on the MR damper; the others: ideal actuator
REFERENCE = "quarter_car_passive"  # the improvements' reference (C_p = 2 kNs/m)
PASSIVE_ESTIMATED = "quarter_car_passive_kalman"  # the estimators on a plant their estimates do not act on
ESTIMATORS = ("kalman", "filtered_integration")
ESTIMATOR_LABELS = {"kalman": "Kalman filter", "filtered_integration": "filtered integration"}
#: velocity -> (the plant's true topic, the estimator's topic)
SIGNALS = {"body_velocity": ("plant/body_velocity", "estimator/body_velocity"),
           "wheel_velocity": ("plant/wheel_velocity", "estimator/wheel_velocity"),
           "damper_velocity": ("damper/velocity", "estimator/damper_velocity")}
KEYS = ("rms_body_acc", "rms_tyre_force", "rms_travel")
IMPROVEMENTS = {"cba": "rms_body_acc", "wcf": "rms_tyre_force", "sws": "rms_travel"}
#: the sensors' noise densities (accelerometer and travel sensor) times these; 1: the data-sheet sensors
NOISE_FACTORS = (0.25, 1.0, 4.0, 16.0, 64.0)
NOISE_PARAMS = ("accel_noise_density", "travel_noise_density")
KALMAN_NOISE = ("accel_noise_std", "travel_noise_std")  # the Kalman filter's measurement noise, scaled alike
#: the estimation errors are taken after the estimators' start-up (the high-pass integrator started from one noisy
#: sample, the Kalman filter's bias and offset states), the metrics after the scenario's ``skip_s``
SETTLE_S = 5.0
SEGMENT_S = 8.0  # cross-spectrum segments for the phase lags (Welch, Hann, 50 % overlap)
#: parameters the study sets itself (``mrs study estimation --set`` refuses them)
SWEPT = ("estimator.model", *(f"sensors.{p}" for p in NOISE_PARAMS), *(f"estimator.{p}" for p in KALMAN_NOISE),
         "controller.strategy")


def estimated(strategy_scenario: str, estimator: str, duration: float | None) -> Scenario:
    """``<scenario>_kalman`` with the ``estimator`` node's model set to ``estimator``."""
    sc = load_scenario(f"{strategy_scenario}_kalman", duration=duration)
    return replace(sc, nodes={**sc.nodes, "estimator": replace(sc.nodes["estimator"], model=estimator)})


def errors(series: dict, h: float, skip_s: float, modes: dict[str, float]) -> dict:
    """The estimation error of each velocity (:data:`SIGNALS`) after ``skip_s``, per batch element: RMS as % of the
    true RMS (``rms_error_pct``: {signal: [...]}) and the phase lag [deg] at each of ``modes``
    (``phase_lag_deg``: {signal: {"<mode>_mode": [...]}}, :func:`mr_analysis.spectra.phase_lag_deg`), from
    ``series`` of shape (steps + 1, n)."""
    k0 = int(round(skip_s / h))
    out = {"rms_error_pct": {}, "phase_lag_deg": {}}
    for name, (truth, estimate) in SIGNALS.items():
        x, y = (np.asarray(series[t]).reshape(len(series[t]), -1)[k0:] for t in (truth, estimate))
        out["rms_error_pct"][name] = (100.0 * np.sqrt(np.mean((y - x) ** 2, axis=0) / np.mean(x ** 2, axis=0))).tolist()
        lag = phase_lag_deg(x, y, h, list(modes.values()), SEGMENT_S)
        out["phase_lag_deg"][name] = {f"{m}_mode": lag[j].tolist() for j, m in enumerate(modes)}
    return out


def _element(table: dict, i: int) -> dict:
    """Batch element ``i`` of a nested dict of lists."""
    return {k: _element(v, i) if isinstance(v, dict) else v[i] for k, v in table.items()}


def noise_batch(sc: Scenario) -> dict:
    """The batch of the noise sweep: the sensors' densities times :data:`NOISE_FACTORS`, and a Kalman filter's
    measurement noise with them (:data:`KALMAN_NOISE`: the filter designed for the sensors it has)."""
    factors = np.asarray(NOISE_FACTORS)
    batch = {"sensors": {p: param(sc, "sensors", p) * factors for p in NOISE_PARAMS}}
    if sc.nodes["estimator"].model == "kalman":
        batch["estimator"] = {p: param(sc, "estimator", p) * factors for p in KALMAN_NOISE}
    return batch


def sweep(sc: Scenario, reference: dict, modes: dict, progress: Progress | None) -> dict:
    """One estimated scenario over the noise sweep: per factor the metrics with improvements and the errors."""
    res = simulate(sc, batch=noise_batch(sc), keep=[t for pair in SIGNALS.values() for t in pair],
                   progress=progress.ticker() if progress else None)
    errs = errors(res.series, sc.h, max(sc.skip_s, SETTLE_S), modes)
    rows = [with_improvements({k: float(np.atleast_1d(res.metrics[k])[i]) for k in KEYS}, reference, IMPROVEMENTS)
            | _element(errs, i) for i in range(len(NOISE_FACTORS))]
    if progress:
        progress.advance()
    return {"rows": rows, "series": res.series}


def conclusions(result: dict) -> dict:
    """The study's findings as booleans (asserted on short runs by tests/test_study_estimation.py)."""
    est, strat, noise = result["estimators"], result["strategies"], result["noise_sweep"]
    at = noise["factors"].index(1.0)
    onoff = noise["strategies"]["onoff_skyhook"]
    kalman_noise = est["kalman"]["noise_body_velocity_error_pct"]
    return {
        # on the passive car, every velocity
        "kalman_better_than_filtered_integration": all(
            est["kalman"]["rms_error_pct"][s] < est["filtered_integration"]["rms_error_pct"][s] for s in SIGNALS),
        "kalman_costs_less_comfort": all(
            strat[s]["cba_loss_pts"]["kalman"] < strat[s]["cba_loss_pts"]["filtered_integration"] for s in strat),
        # the MR damper's strategies (a current through the damper's own dynamics) lose more than the ideal actuator's
        "mr_damper_strategies_lose_most_comfort": all(
            min(strat[s]["cba_loss_pts"][e] for s in MR_STRATEGIES)
            > max(strat[s]["cba_loss_pts"][e] for s in strat if s not in MR_STRATEGIES) for e in ESTIMATORS),
        # from the data-sheet sensors up, more noise costs the on/off law comfort, with either estimator
        "comfort_falls_with_sensor_noise": all(
            bool(np.all(np.diff(onoff[e]["cba_improvement_pct"][at:]) < 0.0)) for e in ESTIMATORS),
        # the data-sheet noise is not what limits the Kalman filter: a quarter of it gains less than 10 % of its error
        "datasheet_noise_not_the_limit": kalman_noise[0] > 0.9 * kalman_noise[at],
    }


def run(out: pathlib.Path, duration: float | None = None, show_progress: bool = True) -> dict:
    """The study (module docstring); writes ``estimation.json``, ``report.md`` and the figures to ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    progress = Progress(2 + len(STRATEGIES) * (1 + len(ESTIMATORS)) + len(ESTIMATORS) + 1, "study estimation") \
        if show_progress else None
    tick = (lambda: progress.ticker()) if progress else (lambda: None)
    ref_sc = load_scenario(REFERENCE, duration=duration)
    modes = plant_modes(ref_sc)
    reference = {k: float(v) for k, v in simulate(ref_sc, keep=None, progress=tick()).metrics.items() if k in KEYS}
    if progress:
        progress.advance()
    at = NOISE_FACTORS.index(1.0)
    strategies, noise, traces = {}, {}, {}
    for strategy, name in STRATEGIES.items():
        true = with_improvements({k: float(v) for k, v in simulate(load_scenario(name, duration=duration), keep=None,
                                                                    progress=tick()).metrics.items() if k in KEYS},
                                 reference, IMPROVEMENTS)
        if progress:
            progress.advance()
        runs = {e: sweep(estimated(name, e, duration), reference, modes, progress)["rows"] for e in ESTIMATORS}
        strategies[strategy] = {"true": true, "estimated": {e: rows[at] for e, rows in runs.items()},
                                "cba_loss_pts": {e: true["cba_improvement_pct"] - rows[at]["cba_improvement_pct"]
                                                 for e, rows in runs.items()}}
        noise[strategy] = {e: {"cba_improvement_pct": [r["cba_improvement_pct"] for r in rows],
                               "rms_body_acc": [r["rms_body_acc"] for r in rows],
                               **{f"{sig}_error_pct": [r["rms_error_pct"][sig] for r in rows] for sig in SIGNALS}}
                           for e, rows in runs.items()}
    estimators = {}
    for e in ESTIMATORS:
        passive = sweep(estimated(REFERENCE, e, duration), reference, modes, progress)
        row = passive["rows"][at]
        estimators[e] = {"rms_error_pct": row["rms_error_pct"], "phase_lag_deg": row["phase_lag_deg"],
                         "noise_body_velocity_error_pct": [r["rms_error_pct"]["body_velocity"]
                                                           for r in passive["rows"]]}
        traces[e] = {t: np.asarray(passive["series"][t])[:, at] for pair in SIGNALS.values() for t in pair}
    result = {"reference": {"scenario": REFERENCE, **reference}, "modes_hz": modes,
              "strategies": strategies, "estimators": estimators,
              "noise_sweep": {"factors": list(NOISE_FACTORS),
                              **{p: noise_batch(estimated(REFERENCE, "kalman", duration))["sensors"][p].tolist()
                                 for p in NOISE_PARAMS},
                              "strategies": noise}}
    result["conclusions"] = conclusions(result)
    result["plots"] = [str(p) for p in _plots(out, result, traces, ref_sc.h)]
    if progress:
        progress.advance()
    result["report"] = str(_report(out, result))
    (out / "estimation.json").write_text(json.dumps(result, indent=1))
    return result


def _plots(out: pathlib.Path, result: dict, traces: dict, h: float) -> list[pathlib.Path]:
    strat = result["strategies"]
    bars = {"comfort (CBA)": {LABELS[s]: {"true states": r["true"]["cba_improvement_pct"],
                                          **{ESTIMATOR_LABELS[e]: r["estimated"][e]["cba_improvement_pct"]
                                             for e in ESTIMATORS}} for s, r in strat.items()},
            "road holding (WCF)": {LABELS[s]: {"true states": r["true"]["wcf_improvement_pct"],
                                               **{ESTIMATOR_LABELS[e]: r["estimated"][e]["wcf_improvement_pct"]
                                                  for e in ESTIMATORS}} for s, r in strat.items()}}
    paths = [study_plots.improvement_bars(bars, out / "estimation_improvements.png",
                                          "Quarter car on the motorway: true against estimated states")]
    sweep = result["noise_sweep"]
    curves = {"body velocity error [% RMS]": {}, "CBA improvement over passive [%]": {}}
    for s, per in sweep["strategies"].items():
        for e, row in per.items():
            label = f"{LABELS[s]}, {ESTIMATOR_LABELS[e]}"
            curves["body velocity error [% RMS]"][label] = (sweep["factors"], row["body_velocity_error_pct"])
            curves["CBA improvement over passive [%]"][label] = (sweep["factors"], row["cba_improvement_pct"])
    paths.append(study_plots.line_panels(curves, out / "estimation_noise_sweep.png",
                                         "sensor noise density / data-sheet value", log_x=True,
                                         title="Sensor noise sweep (accelerometer and travel sensor together)"))
    t = np.arange(len(next(iter(traces["kalman"].values())))) * h
    window = (t >= 10.0) & (t < 13.0) if t[-1] >= 13.0 else t >= t[-1] - 3.0
    panels = {}
    for name, (truth, estimate) in SIGNALS.items():
        panels[name.replace("_", " ") + " [m/s]"] = {"true": (t[window], traces["kalman"][truth][window]),
                                                     **{ESTIMATOR_LABELS[e]: (t[window], traces[e][estimate][window])
                                                        for e in ESTIMATORS}}
    paths.append(study_plots.line_panels(panels, out / "estimation_traces.png", "time [s]",
                                         title="Passive quarter car: the estimates against the truth"))
    return paths


def _report(out: pathlib.Path, result: dict) -> pathlib.Path:
    strat, est = result["strategies"], result["estimators"]
    rows = []
    for s, r in strat.items():
        rows.append([LABELS[s], "true", r["true"]["rms_body_acc"], r["true"]["cba_improvement_pct"],
                     r["true"]["wcf_improvement_pct"], r["true"]["sws_improvement_pct"], "", ""])
        for e in ESTIMATORS:
            m = r["estimated"][e]
            rows.append(["", ESTIMATOR_LABELS[e], m["rms_body_acc"], m["cba_improvement_pct"],
                         m["wcf_improvement_pct"], m["sws_improvement_pct"], r["cba_loss_pts"][e],
                         m["rms_error_pct"]["body_velocity"]])
    err_rows = [[ESTIMATOR_LABELS[e], *(est[e]["rms_error_pct"][s] for s in SIGNALS),
                 *(est[e]["phase_lag_deg"][s][f"{m}_mode"] for s in SIGNALS for m in result["modes_hz"])]
                for e in ESTIMATORS]
    modes = result["modes_hz"]
    sweep = result["noise_sweep"]
    lines = [
        "# What estimating the states costs each quarter-car strategy", "",
        "Quarter car (Table 5-2) on the Table 5-3 motorway at 70 mph, each strategy at its Table 5-4 operating "
        "point, on the plant's true velocities and on the estimates of an ADXL355-like body accelerometer and a "
        "linear travel sensor (`mrs study estimation`; issue 19).  Improvements are over the passive damper "
        f"(RMS body acceleration {result['reference']['rms_body_acc']:.4g} m/s^2); `cba loss` = true minus "
        "estimated comfort improvement, in points.", "",
        markdown_table(["strategy", "states", "RMS body acc. [m/s^2]", "CBA [%]", "WCF [%]", "SWS [%]",
                        "CBA loss [pts]", "body velocity error [%]"], rows), "",
        "## The estimators on the passive quarter car", "",
        f"RMS error as % of the true RMS, and phase lag (> 0: the estimate lags) at the body mode "
        f"({modes['body']:.2f} Hz) and the wheel hop ({modes['wheel']:.1f} Hz).", "",
        markdown_table(["estimator", *(f"{s.replace('_', ' ')} error [%]" for s in SIGNALS),
                        *(f"{s.split('_')[0]} lag at {m} [deg]" for s in SIGNALS for m in modes)], err_rows), "",
        "## Sensor noise", "",
        "Both sensors' noise densities times the factor (the Kalman filter's measurement noise with them): the body "
        "velocity error on the passive car, and the comfort improvement of the on/off skyhook.", "",
        markdown_table(["noise factor", *(f"body velocity error, {ESTIMATOR_LABELS[e]} [%]" for e in ESTIMATORS),
                        *(f"on/off CBA, {ESTIMATOR_LABELS[e]} [%]" for e in ESTIMATORS)],
                       [[f, *(est[e]["noise_body_velocity_error_pct"][i] for e in ESTIMATORS),
                         *(sweep["strategies"]["onoff_skyhook"][e]["cba_improvement_pct"][i] for e in ESTIMATORS)]
                        for i, f in enumerate(sweep["factors"])]), "",
        "## Conclusions", "",
        *(f"- {k.replace('_', ' ')}: **{'yes' if v else 'no'}**" for k, v in result["conclusions"].items()), "",
        "## Figures", "", *(f"![]({pathlib.Path(p).name})" for p in result["plots"]), "",
    ]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path
