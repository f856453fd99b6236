"""The ``mrs`` command line (DESIGN 5).  ``./mrs`` sets up and builds, then calls this.

Every verb takes ``--json`` to print one JSON object on stdout (SI units unless a key says
otherwise); human-readable output goes to stdout otherwise and progress to stderr.  Errors
print ``error: ...`` on stderr and exit with code 2.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import json
import os
import pathlib
import shutil
import sys
import time

import numpy as np
import yaml

from mr_bringup import live_view
from mr_bringup.scenario import (
    ScenarioError,
    find_scenario_dir,
    load_scenario,
    overriding,
    parse_override,
    scenario_names,
)
from mr_core.block import ParameterError

METRIC_LABELS = {
    "rms_body_acc": ("RMS body acceleration", "m/s^2"),
    "rms_tyre_force": ("RMS dynamic tyre force", "N"),
    "rms_travel": ("RMS suspension travel", "m"),
    "peak_body_acc": ("peak body acceleration", "m/s^2"),
    "peak_tyre_force": ("peak dynamic tyre force", "N"),
    "peak_travel": ("peak suspension travel", "m"),
    "rms_body_acc_wk": ("ISO 2631-1 Wk-weighted RMS", "m/s^2"),
    "vdv_body_acc": ("ISO 2631-1 VDV (Wk)", "m/s^1.75"),
    "dynamic_tyre_load_ratio": ("dynamic tyre load ratio", "-"),
    "liftoff_fraction": ("fraction of time in lift-off", "-"),
    "endstop_hits": ("end-stop hits", ""),
}


def _default_bag(scenario_name: str, verb: str) -> pathlib.Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return pathlib.Path("runs") / f"{scenario_name}-{verb}-{stamp}"


def print_metrics(metrics: dict, reference: dict | None = None, out=sys.stdout) -> None:
    for key, value in metrics.items():
        label, unit = METRIC_LABELS.get(key, (key, ""))
        line = f"  {label:28s} {value:12.5g} {unit}"
        if reference and key in reference and reference[key]:
            line += f"   ({100.0 * (value - reference[key]) / reference[key]:+6.1f} % vs reference)"
        print(line, file=out)


def _progress(message: str) -> None:
    print(message, file=sys.stderr)


def cmd_run(args) -> dict:
    from mr_analysis.analyze import analyze_bag
    from mr_bringup.net_profile import NetPlan
    from mr_bringup.provenance import provenance
    from mr_bringup.runner import run_graph
    from mr_sim.dataflow import schedule_of

    scenario = load_scenario(args.scenario, mode=args.mode, duration=args.duration, overrides=overrides(args))
    scenario = scenario.with_process(args.process, args.own_process or ())
    net = NetPlan.from_args(args.net_profile)  # checked before anything starts: never a plaintext fallback
    bag = pathlib.Path(args.bag) if args.bag else _default_bag(scenario.name, "run")
    exchange = schedule_of(scenario).describe()
    _progress(exchange)
    run = run_graph(scenario, bag, storage=args.storage, log=_progress, compression=args.compression,
                    metadata=provenance(scenario), net=net, live=_live(args))
    result = analyze_bag(run.bag, skip_s=scenario.skip_s, plots=not args.no_plots)
    result["wall_s"] = run.wall_s
    result["exchange"] = exchange
    result["process"] = scenario.process
    result["events"] = run.events  # stale inputs, fail-safes, sensor faults, fallbacks ... (lockstep too)
    if scenario.mode == "realtime":
        result["schedule"] = schedule_report(scenario, run.summaries)
        result["nodes"] = run.summaries
    return result


def schedule_report(scenario, summaries: dict) -> dict:
    """The realtime pacer's schedule figures (``late``, ``caught_up``, ``skipped``, ``steps_due``,
    ``deadline_miss_rate`` = skipped / due, start lateness) and every node's step CPU."""
    pacer = next(n for n, spec in scenario.nodes.items() if spec.role == "pacer")
    s = summaries.get(pacer, {})
    keys = ("steps_due", "steps_run", "late", "caught_up", "skipped", "deadline_miss_rate", "start_lateness_ms")
    return {**{k: s[k] for k in keys if k in s},
            "step_cpu_us": {n: v["step_cpu_us"] for n, v in summaries.items() if "step_cpu_us" in v}}


def cmd_sim(args) -> dict:
    from mr_analysis.analyze import analyze_bag
    from mr_analysis.bags import BagWriter
    from mr_bringup.progress import Progress
    from mr_bringup.provenance import provenance
    from mr_sim.engine import simulate

    scenario = load_scenario(args.scenario, mode="lockstep", duration=args.duration, overrides=overrides(args))
    bag = None if args.no_bag else pathlib.Path(args.bag) if args.bag else _default_bag(scenario.name, "sim")
    if bag is not None and bag.exists():
        raise ScenarioError(f"bag '{bag}' already exists; choose another --bag or remove it")
    t0 = time.perf_counter()
    with Progress(1, f"sim {scenario.name}") as bar:
        res = simulate(scenario, backend=args.backend, keep=None if bag is None else "all", progress=bar.ticker())
    wall = time.perf_counter() - t0
    _progress(res.schedule.describe())
    if bag is None:  # metrics only: the engine's streamed metrics, the numbers analyze gives from a bag
        result = {"metrics": res.metrics, "steps": res.steps, "bag": None}
    else:
        bag.parent.mkdir(parents=True, exist_ok=True)
        partial = bag.with_name(bag.name + ".partial")
        shutil.rmtree(partial, ignore_errors=True)
        meta = provenance(scenario)
        with BagWriter(partial, args.storage, compression=args.compression, metadata=meta) as writer:
            writer.write_series(res.series, res.h, res.frames(scenario))
        partial.rename(bag)
        if args.no_plots and "plant/body_acceleration" in res.series:  # a suspension run: the engine's streamed
            # metrics are the numbers analyze gives from the bag (tested)
            from mr_analysis.analyze import provenance_summary

            result = {"metrics": res.metrics, "steps": res.steps, "bag": str(bag),
                      "provenance": provenance_summary(meta)}
        else:  # the landing metrics come from the recorded histories
            result = analyze_bag(bag, skip_s=scenario.skip_s, plots=not args.no_plots)
    result["wall_s"] = wall
    result["total_wall_s"] = time.perf_counter() - t0
    result["backend"] = res.backend
    result["exchange"] = res.schedule.describe()
    return result


def cmd_analyze(args) -> dict:
    from mr_analysis.analyze import analyze_bag

    return analyze_bag(pathlib.Path(args.bag), skip_s=args.skip_s, reference=args.reference, plots=True,
                       out_dir=args.out)


def cmd_road(args) -> dict:
    from road_profile.psd_road import ISO8608_N0, MPH, fit_psd, generate_profile, iso8608_class, road_constants
    from road_profile.psd_road_plots import plot_profile

    C, w, speed = road_constants(args.profile, args.road_class)
    mph = args.speed_mph if args.speed_mph is not None else speed / MPH
    if not 0 < mph <= 200 or not 1 <= args.duration <= 3600:
        raise ParameterError("--speed-mph must be in (0, 200] and --duration in [1, 3600] s")
    band = (args.band_lo_hz, args.band_hi_hz)
    n = int(round(args.duration / args.dt))
    z, _ = generate_profile(C, w, mph * MPH, args.dt, n, band, args.seed)
    C_fit, w_fit = fit_psd(z, args.dt, mph * MPH, band)
    out = {"C_fit": C_fit, "w_fit": w_fit, "C_target": C, "w_target": w, "speed_mps": mph * MPH,
           "rms_displacement": float(np.std(z))}
    if args.profile == "iso8608":  # the class the fitted PSD falls in, G_d(n0) = C n0^-w
        out["class_target"], out["class_fit"] = args.road_class, iso8608_class(C_fit * ISO8608_N0 ** -w_fit)
    if args.plot:
        plot_profile(np.arange(n) * args.dt, z, args.dt, mph * MPH, C, w, band, args.plot)
        out["plot"] = str(args.plot)
    return out


def cmd_damper_fv(args) -> dict:
    from mr_damper_model.sine_response import sine_response, summary
    from mr_damper_model.sine_response_plots import plot_loops

    resp = sine_response(args.current, args.freq, args.amp_mm)
    out = summary(resp)
    if args.plot:
        plot_loops(resp, args.plot, f"MR damper, {args.current} A, {args.freq} Hz, {args.amp_mm} mm")
        out["plot"] = str(args.plot)
    return out


def cmd_demo(args) -> dict:
    from mr_bringup import demo as demo_mod

    return demo_mod.run_demo(pathlib.Path(args.out), mode="lockstep", duration=args.duration,
                             overrides=overrides(args), force=args.force)


def cmd_sweep(args) -> dict:
    from mr_bringup.sweep import sweep

    return sweep(args.scenario, args.set or (), duration=args.duration, batch_size=args.batch_size, out=args.out,
                 scheduler=args.scheduler, keep_rows=args.json)


def cmd_montecarlo(args) -> dict:
    from mr_bringup.montecarlo import montecarlo

    return montecarlo(args.scenario, args.vary or (), args.set or (), n=args.n, seed=args.seed,
                      percentiles=args.percentiles, duration=args.duration, batch_size=args.batch_size,
                      out=args.out, scheduler=args.scheduler)


def overrides(args) -> list:
    """The ``--set NODE.PARAM=VALUE`` items of the command line (:class:`mr_bringup.scenario.Override`)."""
    return [parse_override(item) for item in getattr(args, "set", None) or ()]


def cmd_valve_size(args) -> dict:
    from mr_damper_model.valve_design import PRESETS, size_valve
    from mr_damper_model.valve_design_plots import plot_design_sweep

    if args.preset not in PRESETS:
        raise ParameterError(f"unknown preset '{args.preset}'; allowed: {', '.join(PRESETS)}")
    out = size_valve(args.preset)
    if args.plot:
        out["plot"] = str(plot_design_sweep(args.preset, args.plot))
    return out


def cmd_drop(args) -> dict:
    from landing_impact.drop_tool import drop, plot_drop

    summary, run = drop(args.preset, args.strut, args.gap_mm, args.yield_kpa, args.sink, args.mass, args.cd,
                        args.bulk_gpa, solver=args.solver)
    if args.plot:
        summary["plot"] = str(plot_drop(run, args.plot, f"{args.preset} {args.strut} strut drop"))
    return summary


#: Entry-point groups through which packages above this one add verbs (mr_studies declares its studies
#: and the force-generator tuning there), so the command line does not depend on them.
STUDY_GROUP, TOOL_GROUP = "mrs.studies", "mrs.tools"


def plugins(group: str) -> dict[str, importlib.metadata.EntryPoint]:
    """The installed entry points of ``group`` by name (a study: a module with ``run(out, duration)``)."""
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=group)}


def plugin(group: str, name: str):
    """The module registered as ``name`` in ``group``; a clear error when its package is not installed."""
    found = plugins(group)
    if name not in found:
        raise ValueError(f"no '{name}' in the installed {group} entry points ({', '.join(found) or 'none'}): "
                         "build the workspace with its mr_studies package (./mrs build)")
    return found[name].load()


#: Options of ``mrs study`` that only some studies take: option -> the studies that do.  ``--set`` is for the
#: studies built on scenarios (the landing and Ch. 4 studies build their runs from presets and test programmes).
STUDY_OPTIONS = {"noise": ("ch4",), "coverage": ("ch4",), "quick": ("ch4",),
                 "set": ("sdof", "quarter-car", "hils-sdof", "hils-quarter-car", "estimation")}


def cmd_study(args) -> dict:
    out = pathlib.Path(args.out or f"runs/study-{args.name}")
    given = [k for k in STUDY_OPTIONS if getattr(args, k)]
    refused = [k for k in given if args.name not in STUDY_OPTIONS[k]]
    if refused:
        raise ValueError(f"mrs study {args.name}: --{', --'.join(refused)} is not an option of this study; "
                         + "; ".join(f"--{k} belongs to {', '.join(STUDY_OPTIONS[k])}" for k in refused))
    study = plugin(STUDY_GROUP, args.name)
    sets = overrides(args)
    swept = [o.text for o in sets if f"{o.section}.{o.key}" in getattr(study, "SWEPT", ())]
    if swept:
        raise ValueError(f"mrs study {args.name}: --set {', --set '.join(swept)}: the study sets this parameter "
                         f"itself; it sets {', '.join(dict.fromkeys(study.SWEPT))}")
    if any(o.section == "graph" and o.key == "duration" for o in sets):
        raise ValueError(f"mrs study {args.name}: give the runs' duration with --duration, not --set graph.duration")
    with overriding(sets):
        return study.run(out, duration=args.duration, **{k: getattr(args, k) for k in given if k != "set"})


def cmd_identify_actuator(args) -> dict:
    from hils_bridge.identify_tool import identify

    params = {}
    for item in args.set or []:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--set {item!r}: expected NAME=VALUE, e.g. rig.transport_delay_s=0.002")
        params[key] = yaml.safe_load(value)
    result = identify(args.backend, duration=args.duration, h=args.h, rms=args.rms_mm * 1e-3, params=params,
                      band_hz=(args.band[0], args.band[1]), target=args.target, plot=args.plot)
    if not args.json:
        result = {k: v for k, v in result.items() if k != "points"}
    return result


def cmd_identify_damper(args) -> dict:
    from mr_damper_model.damper_identify_tool import identify_damper

    return identify_damper(args.bags, params=_names(args.params), start=args.start, plot=args.plot, out=args.out,
                           skip_s=args.skip_s, h=args.h, align=args.align,
                           input_filter_hz=args.input_filter_hz)


def cmd_identify_strut(args) -> dict:
    from mr_damper_model.strut_identify_tool import identify_strut

    return identify_strut(args.bags, params=_names(args.params), isothermal=args.isothermal or (), plot=args.plot,
                          out=args.out, start=args.start, align=args.align, h=args.h)


def _names(text: str | None) -> list[str] | None:
    """``--params A,B,C`` as a list of names (None: the tool's default set)."""
    return [n.strip() for n in text.split(",") if n.strip()] if text else None


def cmd_soak(args) -> dict:
    from mr_bringup.soak import soak

    return soak(args.minutes, args.scenario, args.bag, log=_progress, process=args.process, live=_live(args))


def cmd_bag_repair(args) -> dict:
    from mr_analysis.bag_repair import repair

    return repair(args.bag, args.out).as_dict()


def cmd_export(args) -> dict:
    from mr_analysis.export import export

    return export(args.bag, args.format, args.out, force=args.force)


def cmd_view(args) -> dict:
    """Serve a recorded bag to Foxglove (mr_bringup.bag_view), progress on stderr."""
    from mr_bringup.bag_view import view_bag

    return view_bag(args.bag, speed=args.speed, host=args.host, port=args.port, rate_hz=args.rate, loop=args.loop,
                    log=_progress, wait=not args.no_wait)


def cmd_tune_fl(args) -> dict:
    return plugin(TOOL_GROUP, "tune-fl").tune(args.scenario, duration=args.duration, damper=args.damper)


def cmd_net_setup(args) -> dict:
    from mr_bringup.net_profile import net_setup

    if not args.tls:
        raise ValueError("net-setup writes TLS set-ups only: give --tls (plain SUBNET discovery needs no set-up and "
                         "authenticates nobody, SECURITY.md)")
    return net_setup(args.listen, args.peer or [], pathlib.Path(args.out), ports=args.ports, days=args.days,
                     shm=not args.no_shm)


def cmd_node(args) -> dict:
    """Start one node by hand (the README's "Running across machines"), with this host's TLS profile."""
    from mr_bringup.net_profile import node_env
    from mr_bringup.runner import executable

    env = node_env(args.net_profile, dict(os.environ)) if args.net_profile else dict(os.environ)
    exe = executable(args.package, args.executable)
    if args.net_profile:
        print(f"[mrs] {args.package}/{args.executable} over TLS, port {env['MRS_NET_PORT']} "
              f"(profile {env['FASTRTPS_DEFAULT_PROFILES_FILE']})", file=sys.stderr)
    os.execve(exe, [str(exe), *args.args], env)


def cmd_list(args) -> dict:
    names = scenario_names()
    descriptions = {}
    for name in names:
        doc = yaml.safe_load((find_scenario_dir() / f"{name}.yaml").read_text()) or {}
        descriptions[name] = str((doc.get("graph") or {}).get("description", ""))
    return {"scenarios": names, "descriptions": descriptions, "directory": str(find_scenario_dir())}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mrs", description=(
        "Semi-active MR suspension control on ROS 2.  './mrs demo' runs the default comparison, "
        "'./mrs test' the test suite (both set up .venv and build ros_ws first)."))
    sub = p.add_subparsers(dest="verb", required=True, metavar="VERB")

    def verb(name, func, text, parent=sub):
        sp = parent.add_parser(name, help=text, description=text)
        sp.add_argument("--json", action="store_true", help="print one JSON object on stdout")
        sp.set_defaults(func=func)
        return sp

    sp = verb("demo", cmd_demo, "run the passive and the on/off skyhook quarter-car graphs (lockstep), "
              "record bags, print the comparison, write plots and report.md")
    sp.add_argument("--out", default="runs/demo", help="output directory (default runs/demo); an earlier demo's "
                    "directory is replaced, any other non-empty directory refused unless --force")
    sp.add_argument("--force", action="store_true", help="replace --out even if an earlier demo did not make it")
    sp.add_argument("--duration", type=float, default=None, help="override the scenarios' duration [s]")
    _set_option(sp, "applied to both runs")

    for name, func, text in (("run", cmd_run, "run a scenario as a ROS 2 graph (composed or one process per node), "
                              "record a bag, print metrics"),
                             ("sim", cmd_sim, "run a scenario on the offline engine (same blocks and "
                              "schedule as the graph); same metrics and bag format")):
        sp = verb(name, func, text)
        sp.add_argument("scenario", help="shipped scenario name (see 'mrs list') or path to a .yaml file")
        if name == "run":
            sp.add_argument("--mode", choices=("lockstep", "realtime"), help="override the clock mode")
            sp.add_argument("--process", choices=("composed", "per-node"),
                            help="process layout (DESIGN 4): every node in one graph container (the default) or one "
                            "process per node; overrides graph.process")
            sp.add_argument("--own-process", action="append", metavar="NODE",
                            help="composed, but NODE in a process of its own (repeatable)")
            sp.add_argument("--net-profile", action="append", metavar="[NODE=]FILE",
                            help="run over Fast DDS TCPv4 with mutual TLS: this host's profile from 'mrs net-setup "
                            "--tls' (each process gets a port of the host's range); NODE=FILE for a node started on "
                            "another host (MRS_PREFIX_<node>); files are checked first, the run is refused rather "
                            "than falling back to plaintext")
            _live_options(sp, "--live", "watch the run in Foxglove: serve every graph topic over the Foxglove "
                          "WebSocket protocol on PORT")
        else:
            sp.add_argument("--backend", choices=("auto", "numpy"), default="auto",
                            help="auto: the compiled loop where every block has a kernel (default); numpy: the "
                            "blocks' numpy steps, the nodes' own arithmetic")
        sp.add_argument("--duration", type=float, help="override the duration [s]")
        _set_option(sp)
        sp.add_argument("--bag", help="output bag directory (must not exist; default runs/<scenario>-...)")
        sp.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="bag storage (default mcap)")
        sp.add_argument("--compression", choices=("none", "zstd", "lz4"),
                        help="MCAP chunk compression (default zstd; sqlite3: none)")
        sp.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
        if name == "sim":
            sp.add_argument("--no-bag", action="store_true", help="metrics only: no bag (and no plots)")

    sp = verb("sweep", cmd_sweep, "run the cartesian product of parameter values as vectorised batches on the offline "
              "engine (in-process or on a Dask cluster); a table of every configuration's metrics (docs/sweeps.md)")
    sp.add_argument("scenario", help="shipped scenario name (see 'mrs list') or path to a .yaml file")
    sp.add_argument("--set", action="append", metavar="NODE.PARAM=VALUES",
                    help="START:STOP:COUNT (COUNT points, both ends included), a comma list A,B,C, or one value "
                    "(fixed); repeatable; rows in product order, the first --set varying slowest.  Parameters that "
                    "cannot be batched (graph keys, model, strings, batchable=False) run as batches of their own")
    _table_options(sp)

    sp = verb("montecarlo", cmd_montecarlo, "draw batchable damper/plant/controller parameters from distributions and "
              "run every draw on the offline engine; mean, std, min, max and percentiles of each metric "
              "(docs/sweeps.md)")
    sp.add_argument("scenario", help="shipped scenario name (see 'mrs list') or path to a .yaml file")
    sp.add_argument("--vary", action="append", metavar="NODE.PARAM=DIST:A:B",
                    help="normal:MEAN:SD, uniform:LO:HI or lognormal:MU:SIGMA (of the log); a batchable real block "
                    "parameter; refused if more than 1e-6 of the distribution lies outside the parameter's range, "
                    "else the rare draws beyond it are clipped to it; repeatable")
    _set_option(sp, "one value each (fixed for every run)")
    sp.add_argument("-n", type=int, default=1000, help="runs (default 1000)")
    sp.add_argument("--seed", type=int, default=1, help="seed of the draws, numpy PCG64 (default 1); the draws do "
                    "not depend on --batch-size or --scheduler")
    sp.add_argument("--percentiles", default="5,50,95", help="comma list in [0, 100] (default 5,50,95)")
    _table_options(sp)

    sp = verb("analyze", cmd_analyze, "metrics, spectra and plots (PNG beside the bag) from a bag")
    sp.add_argument("bag", help="rosbag2 bag directory")
    sp.add_argument("--reference", help="a reference bag to compare against (% change, overlaid plots)")
    sp.add_argument("--skip-s", type=float, default=2.0, help="ignore the first seconds (default 2)")
    sp.add_argument("--out", metavar="DIR", help="write the figures to DIR (default: beside the bag); earlier "
                    "figures are never replaced: new ones take the next free number")

    sp = verb("road", cmd_road, "generate a Table 5-3 road (Eq. 5-14) or an ISO 8608 class and fit its PSD in band")
    sp.add_argument("--profile", default="motorway", help="motorway, principal, minor (Table 5-3) or iso8608")
    sp.add_argument("--class", dest="road_class", default="C", help="iso8608: the road class A-H (default C, "
                    "at 20 m/s unless --speed-mph)")
    sp.add_argument("--speed-mph", type=float, default=None, help="vehicle speed (default: Table 5-3)")
    sp.add_argument("--duration", type=float, default=200.0, help="record length [s] (default 200)")
    sp.add_argument("--dt", type=float, default=1e-3, help="sample time [s] (default 1e-3)")
    sp.add_argument("--band-lo-hz", type=float, default=0.1, help="lower band edge [Hz] (default 0.1)")
    sp.add_argument("--band-hi-hz", type=float, default=15.0, help="upper band edge [Hz] (default 15)")
    sp.add_argument("--seed", type=int, default=0, help="random-phase seed")
    sp.add_argument("--plot", help="write Fig. 5-12 (time history and PSD) to this PNG")

    sp = verb("damper-fv", cmd_damper_fv, "the MR damper block under a sinusoidal displacement")
    sp.add_argument("--current", type=float, default=1.0, help="coil current [A], 0-2 (default 1)")
    sp.add_argument("--freq", type=float, default=10.0, help="frequency [Hz] (default 10)")
    sp.add_argument("--amp-mm", type=float, default=2.0, help="displacement amplitude [mm] (default 2)")
    sp.add_argument("--plot", help="write the force/velocity and force/displacement loops to this PNG")

    sp = verb("study", cmd_study, "a thesis study end to end on the offline engine (vectorised sweeps), "
              "with JSON, PNG figures and report.md")
    sp.add_argument("name", choices=tuple(sorted(plugins(STUDY_GROUP))),
                    help="sdof (Sec. 5.5), quarter-car (5.6), landing (3.6), ch4 (Ch. 4), hils-sdof (6.3), "
                         "hils-quarter-car (6.4), estimation (control on measured signals)")
    sp.add_argument("--out", help="output directory (default runs/study-NAME)")
    sp.add_argument("--duration", type=float, help="override every run's duration [s] (default: scenarios')")
    sp.add_argument("--noise", action="store_true", help="ch4: record the pressures through the thesis' "
                    "instruments (0-207 bar transducers, 16-bit A/D; seed 7)")
    sp.add_argument("--coverage", type=int, metavar="SEEDS", help="ch4: repeat the noisy identification over "
                    "SEEDS seeds and report the 95 %% intervals' coverage")
    sp.add_argument("--quick", action="store_true", help="ch4: the short programme (8 tests instead of 33)")
    _set_option(sp, "applied to every scenario the study loads that has the node; refused for a parameter the "
                "study sets itself; sdof, quarter-car, hils-sdof, hils-quarter-car, estimation")

    sp = verb("tune-fl", cmd_tune_fl, "find the force generator gains G, B for the damper model by minimising "
              "the tracking error of F_d = D v under broadband excitation (Sec. 5.3)")
    sp.add_argument("--damper", default="rd1005", choices=("rd1005", "carrera"),
                    help="rd1005 (Ch. 5 set, thesis G = 0.0015, B = 0.6) or carrera (Sec. 6.4 set, force x 0.36, "
                         "Fig. 6-12 sine, thesis G = 0.001, B = 0.8); default rd1005")
    sp.add_argument("--scenario", help="rig scenario (default: the damper's, fl_rig or fl_rig_carrera)")
    sp.add_argument("--duration", type=float, help="override the rig run's duration [s]")

    sp = verb("valve-size", cmd_valve_size, "size the flow-mode MR valve of a landing gear (Sec. 3.5, Tables 3-3, "
              "3-5): stages, wraps, gap, magnetic circuit and performance")
    sp.add_argument("--preset", default="i23", help="i23, lst-ad57, lst-ad275 or lsl-ad275 (default i23)")
    sp.add_argument("--plot", help="write the six panels of Fig. 3-13 (the wraps/stages sweep) to this PNG")

    sp = verb("drop", cmd_drop, "one landing impact (drop test, Sec. 3.4) of the passive or MR strut, integrated "
              "as one stiff ODE to tyre lift-off (or on the offline engine)")
    sp.add_argument("--preset", default="i23", help="i23 (Table 3-1) or lst (Table 3-4)")
    sp.add_argument("--strut", default="mr", choices=("mr", "passive"), help="MR valve or passive orifice")
    sp.add_argument("--gap-mm", type=float, help="MR valve gap [mm] (default: the preset's optimised valve)")
    sp.add_argument("--yield-kpa", type=float, help="constant yield stress [kPa] (default 55)")
    sp.add_argument("--sink", type=float, help="sink velocity [m/s] (default: the preset's)")
    sp.add_argument("--mass", type=float, help="drop mass m_p [kg] (default: the preset's)")
    sp.add_argument("--cd", type=float, help="passive orifice discharge coefficient (default 0.52 for the I-23)")
    sp.add_argument("--bulk-gpa", type=float, help="fluid bulk modulus [GPa] (default 1.7)")
    sp.add_argument("--solver", choices=("radau", "engine"), default="radau",
                    help="radau: the monolithic stiff reference (default); engine: the drop-test and strut blocks on "
                         "the compiled offline engine (50 us MR, 200 us passive exchange step)")
    sp.add_argument("--plot", help="write force/time and force/displacement (Figs. 3-10, 3-12) to this PNG")

    sp = sub.add_parser("identify", help="model updating: fit a model to recorded bags (strut, damper) or "
                        "identify the HILS rig's actuator", description="model updating (issue 16): 'identify damper "
                        "BAG...' fits the MR damper model of Sec. 5.2, 'identify strut BAG...' the Ch. 4 strut, "
                        "'identify actuator' the HILS rig's actuator frequency response (Sec. 6.3.1)")
    kinds = sp.add_subparsers(dest="kind", required=True, metavar="KIND")
    for kind, func, text in (("damper", cmd_identify_damper, "fit the Sims-type MR damper model (Sec. 5.2) to bags "
                              "of damper/displacement, damper/velocity, damper/current_cmd and damper/force"),
                             ("strut", cmd_identify_strut, "fit the MR shock strut model (Ch. 4) to bags of the "
                              "strut rig's tests")):
        kp = verb(kind, func, text, kinds)
        kp.add_argument("bags", nargs="+", metavar="BAG", help="rosbag2 bag directories (MCAP or sqlite3), "
                        "one test each")
        kp.add_argument("--params", metavar="A,B,...", help="parameters to fit (default: the model's identifiable "
                        "set; damper: C_post,C_pre,F_y0,F_ysat,I_sat,tau; strut: mu,tau_y_1A,beta,v_a0,m,tau,P_a0)")
        kp.add_argument("--start", metavar="SPEC", help="start values: damper: comma list of a preset (rd1005, "
                        "carrera), NAME=VALUE items, a fragment .yaml of an earlier --out (default: the model's "
                        "defaults); strut: 'initial' (the thesis' first guesses, default), 'thesis' (its identified "
                        "values) or a fragment / scenario .yaml")
        kp.add_argument("--plot", metavar="PNG", help="write measured against fitted to this PNG")
        kp.add_argument("--out", metavar="FRAGMENT.yaml", help="write the identified parameters as a scenario "
                        "fragment (the node's ros__parameters section)")
        kp.add_argument("--h", type=float, help="sample step [s] (default: the log-time step of "
                        + ("damper/force)" if kind == "damper" else "landing/strut_displacement)"))
        kp.add_argument("--align", choices=("auto", "index", "time"), default="auto",
                        help="index: the k-th message of every topic is sample k; time: interpolate onto a "
                        "uniform grid; auto (default): index when the topics hold equal message counts")
        if kind == "strut":
            kp.add_argument("--isothermal", action="append", metavar="BAG", help="a test simulated with m = 1 "
                            "(the stationary measurements of Fig. 4-11(a)); repeatable")
        if kind == "damper":
            kp.add_argument("--skip-s", type=float, default=0.1, help="leave the first seconds of each bag out "
                            "of the residual (start-up transient; default 0.1)")
            kp.add_argument("--input-filter-hz", type=float, help="zero-phase low-pass of the recorded "
                            "displacement and velocity (measured, noisy inputs; e.g. 50 for a 25 Hz test)")
    for name, parent in (("actuator", kinds), ("identify-actuator", sub)):
        text = ("frequency response of the HILS rig's actuator from a broadband demand (Sec. 6.3.1, Fig. 6-5): "
                "H1, delay from the phase and bandwidth" + ("; same as 'identify actuator'" if parent is sub else ""))
        _actuator_options(verb(name, cmd_identify_actuator, text, parent))

    sp = verb("soak", cmd_soak, "a realtime graph with the recorder for N minutes: late, caught-up and skipped steps, "
              "start lateness, control-input age, dropped messages, resident-memory growth per process")
    sp.add_argument("--minutes", type=float, default=10.0, help="wall time [min] (default 10)")
    sp.add_argument("--scenario", default="quarter_car_onoff", help="scenario (default quarter_car_onoff)")
    sp.add_argument("--bag", help="output bag (default runs/soak-<time>)")
    sp.add_argument("--process", choices=("composed", "per-node"), help="process layout (default: the scenario's)")
    _live_options(sp, "--live", "watch the soak in Foxglove: serve every graph topic over the Foxglove WebSocket "
                  "protocol on PORT")

    sp = verb("net-setup", cmd_net_setup, "make a CA, per-host certificates and keys, and a Fast DDS profile per host "
              "for graphs across machines over TCPv4 with mutual TLS (SECURITY.md); --json prints "
              "{\"profiles\": {HOST: PATH}, \"ca\": PATH}")
    sp.add_argument("--tls", action="store_true", help="TCPv4 with mutual TLS (the only kind of set-up)")
    sp.add_argument("--listen", required=True, metavar="IPV4:PORT", help="this host's address and first listening "
                    "port")
    sp.add_argument("--peer", action="append", metavar="IPV4:PORT", help="another host's address and first port "
                    "(repeatable)")
    sp.add_argument("--ports", type=int, default=16, help="listening ports per host, one per process (default 16)")
    sp.add_argument("--days", type=float, default=365.0, help="certificate lifetime [days] (default 365)")
    sp.add_argument("--no-shm", action="store_true", help="no shared-memory transport between a host's processes")
    sp.add_argument("--out", required=True, help="new directory for the set-up (never overwritten)")

    sp = verb("node", cmd_node, "start one node of a graph by hand (e.g. on another host), like 'ros2 run', "
              "optionally over this host's TLS profile")
    sp.add_argument("--net-profile", metavar="FILE", help="this host's profile from 'mrs net-setup --tls' (checked "
                    "first; the node gets the first free port of the host's range)")
    sp.add_argument("package", help="ROS 2 package, e.g. mr_controllers")
    sp.add_argument("executable", help="its executable, e.g. controller_node")
    sp.add_argument("args", nargs=argparse.REMAINDER, help="the node's arguments (--ros-args ...)")

    sp = verb("bag-repair", cmd_bag_repair, "rebuild a complete bag from an MCAP bag whose recorder was killed "
              "(every flushed chunk is kept)")
    sp.add_argument("bag", help="the damaged bag directory")
    sp.add_argument("--out", help="repaired bag directory (default BAG.repaired; must not exist)")

    sp = verb("export", cmd_export, "a bag's data topics as one table on the pacer's sample times (t, then one "
              "column per topic, SI units in the header): CSV, Parquet or MATLAB .mat (docs/export.md)")
    sp.add_argument("bag", help="the bag directory (MCAP or sqlite3)")
    sp.add_argument("--format", required=True, metavar="csv|parquet|mat", help="output format")
    sp.add_argument("--out", help="output file (default beside the bag: BAG.csv, BAG.parquet or BAG.mat)")
    sp.add_argument("--force", action="store_true", help="replace --out if it exists (refused otherwise)")

    sp = verb("view", cmd_view, "play a recorded bag (MCAP or sqlite3) to Foxglove over the Foxglove WebSocket "
              "protocol at a chosen speed, with Foxglove's play, pause, seek and speed controls; the layout "
              "config/foxglove_layout.json shows it as it shows a live run")
    sp.add_argument("bag", help="rosbag2 bag directory (MCAP or sqlite3), or one .mcap or .db3 file")
    sp.add_argument("--speed", type=float, default=1.0, metavar="X", help="playback speed, x real time (default 1; "
                    "more than 0, at most 1000)")
    _live_options(sp, "--port", "serve the bag over the Foxglove WebSocket protocol on PORT")
    sp.add_argument("--loop", action="store_true", help="start again at the end (until Ctrl-C)")
    sp.add_argument("--no-wait", action="store_true", help="start playing at once (default: when the first "
                    "client subscribes)")

    verb("list", cmd_list, "list the shipped scenarios")
    return p


def _table_options(sp) -> None:
    """The options of the verbs that run batches of configurations (sweep, montecarlo)."""
    sp.add_argument("--duration", type=float, help="override the scenario's duration [s]")
    sp.add_argument("--batch-size", type=int, default=1000, help="configurations per vectorised batch (default "
                    "1000); memory grows with it, not with the number of configurations")
    sp.add_argument("--out", metavar="FILE", help="write every configuration's inputs and metrics to FILE.csv or "
                    "FILE.parquet (streamed batch by batch) or FILE.mat (held in memory until written: for tables "
                    "that fit in memory, at most 1e7 rows); must not exist")
    sp.add_argument("--scheduler", metavar="ADDRESS", help="run the batches on the Dask scheduler at ADDRESS (e.g. "
                    "tcp://host:8786; its workers need the workspace sourced) or 'local' (an embedded cluster, one "
                    "worker process per core); default: in this process")


def _live(args) -> live_view.LiveOptions | None:
    """The ``--live`` options of ``run`` and ``soak`` (None: no live view)."""
    if args.live is None:
        return None
    return live_view.LiveOptions(port=args.live, host=args.live_host, rate_hz=args.live_rate, wait=args.live_wait)


def _live_options(sp, flag: str, text: str) -> None:
    """The options of a Foxglove WebSocket server (``run --live``, ``view``)."""
    lo, hi = live_view.RATE_RANGE_HZ
    port = dict(nargs="?", const=live_view.DEFAULT_PORT) if flag == "--live" else dict(default=live_view.DEFAULT_PORT)
    prefix = "--live-" if flag == "--live" else "--"
    sp.add_argument(flag, type=int, metavar="PORT", **port,
                    help=f"{text} (default {live_view.DEFAULT_PORT}; 0: any free port), decimated to {prefix}rate")
    sp.add_argument(f"{prefix}host", default=live_view.DEFAULT_HOST, metavar="ADDRESS",
                    help=f"address to listen on (default {live_view.DEFAULT_HOST}, this machine only; the protocol "
                    "has no authentication: see SECURITY.md before widening it)")
    sp.add_argument(f"{prefix}rate", type=float, default=live_view.DEFAULT_RATE_HZ, metavar="HZ",
                    help=f"messages per second and topic sent to the viewer (default {live_view.DEFAULT_RATE_HZ:g}; "
                    f"{lo:g} to {hi:g})")
    if flag == "--live":
        sp.add_argument("--live-wait", action="store_true", help="start the graph only once a viewer has "
                        "subscribed, so it sees the run from its first step (every node composed)")


def _set_option(sp, note: str = "") -> None:
    sp.add_argument("--set", action="append", metavar="NODE.PARAM=VALUE",
                    help="override a node's parameter (e.g. controller.I_max=0.3) or a graph key (graph.duration=10), "
                         "validated as in the scenario file; repeatable" + (f"; {note}" if note else ""))


def _actuator_options(sp) -> None:
    """The options of ``identify actuator`` (and of its alias ``identify-actuator``)."""
    sp.add_argument("--backend", choices=("sim", "udp"), default="sim",
                    help="sim: the simulated rig in-process; udp: through the UDP protocol (default sim)")
    sp.add_argument("--target", help="udp: a real-time target host:port (default: start udp_rig_sim on loopback)")
    sp.add_argument("--duration", type=float, default=60.0, help="excitation length [s] (default 60)")
    sp.add_argument("--h", type=float, default=1e-3, help="exchange step [s] (default 1e-3)")
    sp.add_argument("--rms-mm", type=float, default=0.5, help="RMS displacement demand [mm] (default 0.5)")
    sp.add_argument("--band", type=float, nargs=2, default=(2.0, 40.0), metavar=("LO", "HI"),
                    help="band of the delay estimate [Hz] (default 2 40)")
    sp.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="a bridge/rig parameter, e.g. rig.transport_delay_s=0.002 (repeatable)")
    sp.add_argument("--plot", help="write Fig. 6-5 (magnitude and phase) to this PNG")


def print_fit(result: dict) -> None:
    """The estimates of an identification with their 95 % intervals, and the fit residual."""
    for name, p in result["parameters"].items():
        lo, hi = p["ci95"]
        start = f"   (start {p['start']:.6g})" if "start" in p else ""
        print(f"  {name:10s} {p['value']:14.6g}  95 % CI [{lo:.6g}, {hi:.6g}] {p.get('unit', '')}{start}")
    print(f"  residual RMS {result['residual_rms']:.6g} over {result['n_residuals']} samples"
          + (f" (start model: {result['residual_rms_start']:.6g})" if "residual_rms_start" in result else ""))
    for key in ("fragment", "plot"):
        if key in result:
            print(f"  {key}: {result[key]}")


def human(verb: str, result: dict) -> None:
    if verb in ("sweep", "montecarlo"):
        print(importlib.import_module(f"mr_bringup.{verb}").summary_text(result))
    elif "metrics" in result:
        print(f"{result.get('steps', '?')} steps, bag: {result.get('bag')}")
        origin = result.get("provenance") or {}
        if origin:
            seeds = ", ".join(f"{n} {s}" for n, s in origin.get("seeds", {}).items())
            print(f"  made by: {origin.get('command', '?')} (scenario {origin.get('scenario', '?')}, mrs "
                  f"{origin.get('version', '?')}, commit {origin.get('commit', '?')}, {origin.get('created', '?')}"
                  + (f"; seeds: {seeds}" if seeds else "") + ")")
        print_metrics(result["metrics"], result.get("reference_metrics"))
        for plot in result.get("plots", []):
            print(f"  plot: {plot}")
        for note in result.get("notes", []):
            print(f"  note: {note}")
    elif verb == "study":
        print(f"report: {result['report']}")
        for plot in result["plots"]:
            print(f"plot: {plot}")
    elif "parameters" in result and "residual_rms" in result:
        print_fit(result)
    elif verb == "list":
        width = max(map(len, result["scenarios"]))
        for name in result["scenarios"]:
            print(f"{name:{width}s}  {result['descriptions'][name]}")
        print(f"\n(scenario files in {result['directory']})")
    elif verb == "view":
        print(f"{result['messages_sent']} of {result['messages_in_bag']} messages sent on {len(result['topics'])} "
              f"topics: {result['duration_s']:.3f} s of bag in {result['wall_s']:.2f} s at {result['speed']:g}x "
              f"({result['url']})" + (", interrupted" if result["interrupted"] else ""))
        for topic, msgtype in result["skipped_topics"].items():
            print(f"  skipped {topic}: {msgtype} is not in the ROS 2 Jazzy type store")
    elif verb == "demo":
        from mr_bringup import demo as demo_mod

        print(demo_mod.comparison_table(result["passive"], result["controlled"], result["headings"]))
        print(f"\nreport: {result['report']}\nbags: {', '.join(result['bags'])}")
    else:
        for k, v in result.items():
            print(f"{k}: {v}")


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args.func(args)
    # ScenarioError and ParameterError are ValueErrors; GraphError is a RuntimeError
    except (ValueError, FileNotFoundError, FileExistsError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result, default=_json_default))
    else:
        human(args.verb, result)
    return 0


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


if __name__ == "__main__":
    raise SystemExit(main())
