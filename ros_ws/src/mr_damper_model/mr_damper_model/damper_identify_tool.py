"""``mrs identify damper``: the Sims-type MR damper model (thesis Sec. 5.2) updated from recorded bags.

Each bag holds a test of the damper: ``damper/displacement`` x2 (m), ``damper/velocity`` v (m/s),
``damper/current_cmd`` I (A) and the measured ``damper/force`` F (N) -- what the displacement rig scenario
``fl_rig`` (Sec. 5.4) records, and what ``ros2 bag record`` of the same topics records.  The
:class:`~mr_damper_model.dynamic_damper.MRDamper` block is re-simulated from each bag's x2, v and I
(:func:`mr_sim.replay.replay`, compiled kernels, the batch axis holding the parameter sets of a Jacobian), and
its parameters are fitted by bounded least squares (:func:`mr_analysis.fitting.fit`) to the residual

    r_k = F_model(t_k) - F_measured(t_k),   t_k >= t_0 + skip_s      [N]

of every bag, with standard errors and 95 % confidence intervals from the Jacobian at the optimum.

Which parameters.  Fitted by default: ``C_post``, ``C_pre``, ``F_y0``, ``F_ysat``, ``I_sat`` and ``tau``,
the ones that shape the force in the 0-25 Hz band of a broadband test: the post-yield viscous slope and the
off-state yield force (the force at 0 A), the field-induced yield force and its saturation (the force per
ampere and its fall at large currents), the pre-yield slope (the yield velocity, where the force rises near
velocity reversals) and the field lag (how the force follows the current steps of a controller).  Fixed by
default: ``k`` and ``m_f``, the compressibility spring and the fluid mass, which act through the fluid mode
at sqrt(k / m_f) / 2 pi = 290 Hz.  A simulated record resolves that mode (on 4 s of ``fl_rig`` with the load
cell's noise both come out with 0.3-0.4 % standard errors, correlated 0.93 with each other), but it lies far
above the 0-25 Hz band in which the thesis validated the model ("has not been validated above 25Hz. At high
frequencies, seal friction effects and device joints may have an important role", Sec. 5.5), where a real
rig's load cell, fixtures and joints ring too: fitted to a real record, k and m_f would take up those.  Also
fixed: ``I_max`` (the amplifier's limit), ``force_scale`` (the rig's scaling, Sec. 6.4), ``n_sub`` (numerics);
``x0`` is set per bag to its first displacement (the block starts at rest there, so ``skip_s`` leaves out the
start-up transient of a record that starts in motion).  Any other float parameter may be fitted with
``params``.

Time base.  A bag of this project (``mrs sim``, ``mrs run``) logs sample k of every topic at the same time.
``ros2 bag record`` logs each topic's receive time, jittered and independent per topic (mr_analysis.signals).
``align="index"`` takes the k-th message of every topic as sample k (DESIGN 4: in a lockstep graph the k-th
message on a topic belongs to step k), ``"time"`` interpolates every topic onto a uniform grid of step h over
their common span; ``"auto"`` (default) is ``index`` when the four topics hold the same number of messages
(a recording that lost none) and ``time`` otherwise.  ``time`` is as good as the receive times: a transport
latency that differs between topics by a fraction of a step shifts them against each other by that much, which
``index`` does not see.  ``h`` defaults to the force's :func:`~mr_analysis.signals.record_step`; give it for a
recording whose log times are not the sample times (a lockstep graph recorded on the wall clock runs faster
than real time).

Measured inputs.  The model takes x2, v and I as exact (an output-error fit: the noise is in the force).  On
a displacement-controlled rig that records its digital demand they are; a recorded *measurement* of x2 and v
(an inductive transducer, a derived velocity: mr_analysis.instruments) drives the model's stiff compressibility
spring with its noise -- 5 um of displacement noise is k 5 um = 50 N from one step to the next -- and biases
every estimate (errors in variables: with the DAMPER_RIG channels on a 4 s fl_rig record, C_post by 50 standard
errors).  ``input_filter_hz`` low-passes x2 and v with zero phase above the excitation band (50 Hz, twice the
25 Hz edge of the fl_rig input, brings every estimate back within 3 standard errors there); the current is a
command, never filtered.

HILS bags.  A bag of a HILS graph (Sec. 6.2, ``hils_sdof_sim``) records the displacement and velocity the
plant *demands*; the specimen moves as the rig's 40 Hz displacement loop makes it, about 6 ms later and
attenuated towards 25 Hz (``mrs identify actuator``), and the bridge records no measured motion.  Fitted to
such a bag the model is wrong by that lag: on 5 s of ``hils_sdof_sim`` the residual is 56 % of the force's RMS
and F_y0 and F_ysat come out off by 100 % and more (a pure 6 ms delay of the demand still leaves 30 %).  Identify
a specimen from the rig's measured displacement instead.
"""

from __future__ import annotations

import pathlib
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mr_analysis import fitting
from mr_analysis.signals import aligned, read_signals, zero_phase_lowpass
from mr_core.block import ParameterError, resolve_params
from mr_damper_model.carrera_damper import CarreraDamper
from mr_damper_model.dynamic_damper import MRDamper
from mr_sim.replay import replay

INPUTS = MRDamper.INPUTS
FORCE = "damper/force"
KINEMATICS = ("damper/displacement", "damper/velocity")
TOPICS = (*INPUTS, FORCE)
#: the start presets: name -> block whose defaults are the start (and the fragment's ``model``)
PRESETS = {"rd1005": MRDamper, "carrera": CarreraDamper}
MODEL_NAMES = {MRDamper: "mr_dynamic", CarreraDamper: "mr_carrera"}
DEFAULT_PARAMS = ("C_post", "C_pre", "F_y0", "F_ysat", "I_sat", "tau")
#: never fitted (besides the integer n_sub): x0 is each bag's first displacement
NOT_FITTED = ("x0",)


@dataclass
class Record:
    """One bag's test on one time base: the block's inputs and the measured force, each ``(T,)``."""

    bag: str
    h: float
    alignment: str
    inputs: dict[str, np.ndarray]
    force: np.ndarray

    @property
    def t(self) -> np.ndarray:
        return self.h * np.arange(len(self.force))


def load_record(bag: str | pathlib.Path, h: float | None = None, align: str = "auto",
                input_filter_hz: float | None = None) -> Record:
    """The four damper topics of ``bag`` on one time base (module docstring, "Time base"), the displacement and
    velocity low-passed (zero phase) at ``input_filter_hz`` if given ("Measured inputs")."""
    step, alignment, values = aligned(read_signals(bag, TOPICS), FORCE, align, h, str(bag))
    if len(values[FORCE]) < 3:
        raise ValueError(f"bag '{bag}' holds fewer than 3 samples of the damper topics")
    inputs = {t: values[t] for t in INPUTS}
    if input_filter_hz is not None:
        for t in KINEMATICS:
            inputs[t] = zero_phase_lowpass(inputs[t], step, input_filter_hz)
    return Record(str(bag), float(step), alignment, inputs, values[FORCE])


def parse_start(start: str | Mapping | None) -> tuple[type[MRDamper], dict]:
    """The block and the start values given by ``start``: a mapping of values, or a comma list of presets
    (rd1005, carrera), NAME=VALUE items and fragment files (``--out`` of an earlier identification), applied in
    order."""
    block, values = MRDamper, {}
    if start is None or isinstance(start, Mapping):
        return block, dict(start or {})
    for item in filter(None, (s.strip() for s in str(start).split(","))):
        name, sep, value = item.partition("=")
        if sep:
            values[name.strip()] = _number(value.strip())
        elif item.endswith((".yaml", ".yml")):
            block, frag = _fragment(pathlib.Path(item))
            values.update(frag)
        elif item in PRESETS:
            block = PRESETS[item]
        else:
            raise ValueError(f"--start item {item!r} is invalid; allowed: a preset ({', '.join(PRESETS)}), "
                             "NAME=VALUE, or a fragment .yaml file written by --out")
    return block, values


def _number(text: str):
    """A NAME=VALUE item's value: a number (``3e-3`` too, which YAML 1.1 reads as a string), else YAML's reading."""
    try:
        return float(text)
    except ValueError:
        return yaml.safe_load(text)


def _fragment(path: pathlib.Path) -> tuple[type[MRDamper], dict]:
    if not path.is_file():
        raise FileNotFoundError(f"start fragment '{path}' does not exist")
    doc = yaml.safe_load(path.read_text()) or {}
    try:
        params = dict(doc["damper"]["ros__parameters"])
    except (KeyError, TypeError):
        raise ValueError(f"'{path}' is not a damper fragment (damper: ros__parameters: ...)") from None
    model = params.pop("model", "mr_dynamic")
    models = {v: k for k, v in MODEL_NAMES.items()}
    if model not in models:
        raise ValueError(f"'{path}': damper model {model!r} is invalid; allowed: {', '.join(models)}")
    return models[model], params


def identify_damper(bags: Iterable[str | pathlib.Path], params: Iterable[str] | None = None,
                    start: str | Mapping | None = None, plot: str | pathlib.Path | None = None,
                    out: str | pathlib.Path | None = None, skip_s: float = 0.1,
                    h: float | None = None, align: str = "auto", input_filter_hz: float | None = None) -> dict:
    """Fit the MR damper model to ``bags`` (module docstring); the JSON result of ``mrs identify damper``.

    ``params``: the names to fit (default :data:`DEFAULT_PARAMS`); ``start``: see :func:`parse_start`; ``plot``:
    a PNG of measured against fitted force; ``out``: the scenario fragment of the identified damper.
    """
    t_wall = time.perf_counter()
    bags = [str(b) for b in bags]
    if not bags:
        raise ValueError("identify damper: give at least one bag")
    block_cls, given = parse_start(start)
    specs = {s.name: s for s in block_cls.PARAMS}
    try:
        base = resolve_params(block_cls.PARAMS, given, f"--start ({MODEL_NAMES[block_cls]})")
    except ParameterError as exc:
        raise ValueError(str(exc)) from None
    names = tuple(dict.fromkeys(params or DEFAULT_PARAMS))
    fittable = [s.name for s in block_cls.PARAMS if s.kind == "float" and s.batchable and s.name not in NOT_FITTED]
    bad = [n for n in names if n not in fittable]
    if bad:
        raise ValueError(f"cannot fit {', '.join(bad)}; fittable parameters: {', '.join(fittable)}")
    if not skip_s >= 0.0:
        raise ValueError(f"skip_s = {skip_s} s is invalid; allowed: >= 0 s")
    records = [load_record(b, h, align, input_filter_hz) for b in bags]
    windows = [_window(r, skip_s) for r in records]
    bounds = {n: _bounds(n, specs, base, names) for n in names}

    def simulate(values: dict[str, np.ndarray]) -> list[np.ndarray]:
        """Each record's model force on its residual window, ``(m, samples)`` for m parameter sets."""
        return [replay(block_cls(), {**base, **values, "x0": float(rec.inputs[INPUTS[0]][0])}, rec.inputs,
                       rec.h)[FORCE].T[:, ks] for rec, ks in zip(records, windows)]

    def residuals(values: dict[str, np.ndarray]) -> np.ndarray:
        return np.hstack([f - rec.force[ks] for f, rec, ks in zip(simulate(values), records, windows)])

    start_values = {n: base[n] for n in names}
    start_rms = float(np.sqrt(np.mean(residuals({n: np.array([v]) for n, v in start_values.items()}) ** 2)))
    result = fitting.fit(residuals, start_values, bounds)
    fitted = {n: np.array([v]) for n, v in result.values.items()}
    per_bag = [float(np.sqrt(np.mean((f[0] - rec.force[ks]) ** 2)))
               for f, rec, ks in zip(simulate(fitted), records, windows)]
    summary = result.as_dict()
    for n in names:
        summary["parameters"][n].update(start=start_values[n], unit=specs[n].unit)
    fixed = {n: v for n, v in base.items() if n not in names and n != "x0"}
    out_dict = {"model": MODEL_NAMES[block_cls], **summary, "residual_rms_start": start_rms,
                "fixed": fixed, "skip_s": skip_s, "input_filter_hz": input_filter_hz,
                "bags": [{"bag": r.bag, "samples": len(r.force), "h": r.h, "alignment": r.alignment,
                          "residual_rms": rms, "force_rms": float(np.sqrt(np.mean(r.force[ks] ** 2)))}
                         for r, ks, rms in zip(records, windows, per_bag)]}
    if out:
        values = {k: v for k, v in {**given, **result.values}.items() if k not in NOT_FITTED}
        out_dict["fragment"] = str(write_fragment(out, block_cls, result, values, bags))
    if plot:
        starts = simulate({n: np.array([v]) for n, v in start_values.items()})
        out_dict["plot"] = str(plot_fit(records, windows, simulate(fitted), starts, plot))
    out_dict["wall_s"] = time.perf_counter() - t_wall
    return out_dict


def _window(rec: Record, skip_s: float) -> np.ndarray:
    """The samples of the residual: from ``skip_s`` on."""
    first = int(np.ceil(skip_s / rec.h - 1e-9))
    if first >= len(rec.force):
        raise ValueError(f"bag '{rec.bag}': {len(rec.force)} samples of {rec.h} s leave nothing after skipping "
                         f"the first {skip_s} s")
    return np.arange(first, len(rec.force))


def _bounds(name: str, specs: dict, base: dict, names: tuple[str, ...]) -> tuple[float, float]:
    """A parameter's range, tightened by C_pre >= C_post when only one of the two is fitted."""
    lo, hi = specs[name].lo, specs[name].hi
    if name == "C_post" and "C_pre" not in names:
        hi = min(hi, base["C_pre"])
    if name == "C_pre" and "C_post" not in names:
        lo = max(lo, base["C_post"])
    return lo, hi


def write_fragment(path, block_cls, result: fitting.FitResult, values: Mapping, bags: list[str]) -> pathlib.Path:
    """The identified damper as a scenario fragment ``damper: ros__parameters: {model, ...}`` (the fitted values,
    with their 95 % intervals as comments, and any value the start set)."""
    path = pathlib.Path(path)
    ci = dict(zip(result.names, result.ci95))
    lines = [f"# MR damper identified by `mrs identify damper` from {', '.join(bags)}",
             f"# residual RMS {result.residual_rms:.6g} N over {result.n_residuals} samples; 95 % intervals below.",
             "# Use: as the damper section of a scenario (mr_bringup/config/scenarios), or as a ROS 2 params file:",
             "#   ros2 run mr_damper_model mr_damper_node --ros-args --params-file THIS_FILE",
             "damper:", "  ros__parameters:", f"    model: {MODEL_NAMES[block_cls]}"]
    for name, value in values.items():
        note = f"  # 95 % CI [{ci[name][0]:.6g}, {ci[name][1]:.6g}]" if name in ci else ""
        scalar = yaml.safe_dump(float(value) if name in ci else value).splitlines()[0]  # YAML's own number form
        lines.append(f"    {name}: {scalar}{note}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def plot_fit(records: list[Record], windows, fitted: list[np.ndarray], starts: list[np.ndarray],
             path: str | pathlib.Path, window_s: float = 1.0) -> pathlib.Path:
    """Measured against fitted (and start-model) force: the first ``window_s`` of each bag's residual window in
    time, and force against velocity over all of it."""
    fig = Figure(figsize=(12, 3.6 * len(records)), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(records), 2))
    for (ax_t, ax_v), rec, ks, f, s in zip(axes, records, windows, fitted, starts):
        t, v = rec.t[ks], rec.inputs["damper/velocity"][ks]
        show = t < t[0] + window_s
        ax_t.plot(t[show], rec.force[ks][show], lw=1.0, label="measured")
        ax_t.plot(t[show], f[0][show], lw=1.0, ls="--", label="fitted")
        ax_t.plot(t[show], s[0][show], lw=0.8, alpha=0.6, label="start model")
        ax_t.set(xlabel="time from the bag's start [s]", ylabel="damper force [N]",
                 title=f"{pathlib.Path(rec.bag).name}: force / time")
        ax_v.plot(v, rec.force[ks], ".", ms=1.5, label="measured")
        ax_v.plot(v, f[0], ".", ms=1.0, label="fitted")
        ax_v.set(xlabel="damper velocity [m/s]", ylabel="damper force [N]", title="force / velocity")
        for ax in (ax_t, ax_v):
            ax.grid(alpha=0.3)
            ax.legend(loc="upper right", fontsize=8)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=110)
    return pathlib.Path(path)
