"""``mrs identify strut``: the Ch. 4 strut parameters from recorded tests (model updating, thesis Secs. 4.4-4.5).

The thesis updated its model by hand, test by test: the viscosity and the 1 A yield stress from the quasi-steady
pressure drops (Sec. 4.4), the bulk modulus from the velocity-step transient (Sec. 4.5.1), the initial gas
volume from the stationary measurements and the gas exponent from the sines (Sec. 4.5.2), the field lag from the
current steps (Sec. 4.5.4).  Here all of them are fitted at once, by nonlinear least squares
(:mod:`mr_analysis.fitting`, scipy's trust-region reflective method) on the two measured pressures of every
test::

    min over theta   sum over tests, samples k   (P_2,sim(t_k; theta) - P_2,k)^2 + (P_1,sim(t_k; theta) - P_1,k)^2

each test re-simulated from its own recorded stroke, stroke rate and current (the lockstep graph's arithmetic:
the valve field then the strut, each by :func:`mr_sim.replay.replay`, one compiled loop per test over the batch
of parameter sets).  Pressures, not the force:
the load cell also reads the seal friction, which Sec. 4.5.3 models pressures to eliminate.  The estimates'
standard errors come from the Jacobian at the optimum (``s^2 (J^T J)^-1``), their 95 % intervals are +-1.96 of
them.

A test starts at rest at full extension (``x = 0``); its mean gas pressure before the motion is its ``P_a0`` (as
Sec. 4.5.2 took the initial gas pressure "according to the experimental reading").  Tests listed as *isothermal* (the
stationary measurements, Fig. 4-11(a)) are simulated with ``m = 1``, as the thesis did; their samples still
inform every other parameter.  Bags are read with :func:`mr_analysis.signals.read_signals`, so a bag written by
``mrs run``/``mrs sim`` and one recorded on a rig by ``ros2 bag record`` are read alike, and put on one time base
by :func:`mr_analysis.signals.aligned` (message index when no message was lost, else interpolated in time), whose
step is the re-simulation step.
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import yaml

from mr_analysis import fitting, signals
from mr_damper_model.oleo_strut import STRUT_PRESETS, OleoStrut
from mr_damper_model.valve_field import ValveField
from mr_sim.replay import replay


@dataclass(frozen=True)
class Parameter:
    """A fitted parameter: where it lives, its bounds and the thesis' values."""

    section: str          # scenario section: "strut" or "valve_field"
    param: str            # parameter of that section's block
    lower: float
    upper: float
    identified: float     # the thesis' updated value (Ch. 4)
    initial: float        # the thesis' first guess (the "initial model")
    unit: str
    source: str
    least_start: float = 0.0   # the fit starts here at the least (see :data:`PARAMETERS`)


#: The six parameters Ch. 4 updated, by the names of ``--params``.
PARAMETERS = {
    "mu": Parameter("strut", "viscosity", 0.01, 2.0, 0.14, 0.1, "Pa s", "Sec. 4.4, Fig. 4-7"),
    "tau_y_1A": Parameter("valve_field", "tau_y_1A", 0.0, 1.5e5, 43e3, 16e3, "Pa", "Sec. 4.4, Figs. 4-7, 4-8"),
    "beta": Parameter("strut", "beta", 2e7, 5e9, 0.3e9, 1.7e9, "Pa", "Sec. 4.5.1, Fig. 4-10"),
    "v_a0": Parameter("strut", "v_a0", 1e-5, 3e-4, 66e-6, 60e-6, "m^3", "Sec. 4.5.2, Fig. 4-11(a)"),
    "m": Parameter("strut", "m", 1.0, 1.67, 1.33, 1.1, "", "Sec. 4.5.2, Fig. 4-11(b)"),
    "tau": Parameter("valve_field", "tau", 0.0, 0.05, 1.8e-3, 0.0, "s", "Sec. 4.5.4, Fig. 4-16", 0.5e-3),
    # the charge, shared by the tests of one filling; its start is read from the bags (:attr:`Test.initial_pressure`)
    "P_a0": Parameter("strut", "P_a0", 1e5, 1e7, 7.5e5, np.nan, "Pa", "Sec. 4.1 (7.5 bar at full extension)"),
}
#: The gas charge: fitted with the model by default (a reading's error would bias every estimate: with the
#: 10 kPa noise of the 207 bar transducers, 100 rest samples leave 1 kPa, several standard errors of the model's
#: parameters over a programme of 10^5 samples); without it in ``--params`` each test's rest reading is its P_a0.
CHARGE = "P_a0"
#: The parameters ``--params`` fits by default: the six Ch. 4 updated and the charge.
DEFAULT_PARAMS = tuple(PARAMETERS)
# A lag far below the sample step has no gradient (exp(-h / tau) -> 0 faster than any power of tau), so a fit
# from "no lag" starts at 0.5 ms, ten 50 us steps of the current-step tests.

#: Relative tolerance of the fit on the cost and on the parameters (scipy's ftol, xtol).
FTOL = 1e-8

#: Strut substeps of the re-simulation, as in the Ch. 4 scenarios: within 0.2 % of 10 substeps over the programme.
SUBSTEPS = 2

#: What a test's bag must hold (the stroke rate is optional: differentiated from the stroke when absent).
REQUIRED = ("landing/strut_displacement", "landing/current_cmd", "landing/pressure_fluid", "landing/pressure_gas")
RATE = "landing/strut_velocity"


def model(values: Mapping[str, float] | None = None) -> dict[str, dict]:
    """The Ch. 4 prototype's strut and valve-field parameters (``STRUT_PRESETS["ch4_prototype"]``), with
    ``values`` (names of :data:`PARAMETERS`) put in their sections."""
    sections = {"strut": {**STRUT_PRESETS["ch4_prototype"], "n_sub": SUBSTEPS}, "valve_field": {}}
    for name, value in (values or {}).items():
        spec = PARAMETERS[name]
        sections[spec.section][spec.param] = value
    return sections


INITIAL_MODEL = {name: p.initial for name, p in PARAMETERS.items() if name != CHARGE}
THESIS_MODEL = {name: p.identified for name, p in PARAMETERS.items() if name != CHARGE}


@dataclass
class Test:
    """One recorded test on a uniform time base: stroke (m), rate (m/s), current (A), pressures (Pa)."""

    name: str
    h: float
    stroke: np.ndarray
    rate: np.ndarray
    current: np.ndarray
    pressure_fluid: np.ndarray
    pressure_gas: np.ndarray
    isothermal: bool = False

    @property
    def initial_pressure(self) -> float:
        """``P_a0`` (Pa): the mean gas pressure while the strut rests at full extension before the test moves (the
        first sample at least)."""
        moved = np.flatnonzero(np.abs(self.stroke) > 1e-7)
        rest = self.pressure_gas[:max(int(moved[0]) if moved.size else self.stroke.size, 1)]
        return float(np.mean(rest))

    @property
    def measured(self) -> np.ndarray:
        """``(2N,)`` the measured P_2 then P_1."""
        return np.concatenate([self.pressure_fluid, self.pressure_gas])


def load_test(bag: str | pathlib.Path, isothermal: bool = False, align: str = "auto", h: float | None = None) -> Test:
    """A :class:`Test` from a bag (see the module docstring; ``align`` and ``h`` as in
    :func:`mr_analysis.signals.aligned`); refuses a bag without the :data:`REQUIRED` topics."""
    data = signals.read_signals(bag, REQUIRED)
    try:
        data.update(signals.read_signals(bag, (RATE,)))
    except signals.MissingTopicsError:
        pass                                     # a rig that records the stroke only: differentiated below
    step, _, on = signals.aligned(data, "landing/strut_displacement", align, h, str(bag))
    x = on["landing/strut_displacement"]
    if x.size < 10:
        raise ValueError(f"bag '{bag}': {x.size} samples; a test needs at least 10")
    if abs(x[0]) > 1e-4:
        raise ValueError(f"bag '{bag}': the test starts at a stroke of {x[0] * 1e3:.2f} mm; a strut test must start "
                         "at rest at full extension (0 mm), where P_a0 is read")
    rate = on[RATE] if RATE in on else np.gradient(x, step)
    return Test(pathlib.Path(bag).name, step, x, rate, on["landing/current_cmd"], on["landing/pressure_fluid"],
                on["landing/pressure_gas"], isothermal)


def simulate(test: Test, values: Sequence[Mapping[str, float]], base: Mapping[str, float] | None = None) -> dict:
    """The strut's pressures ``{"fluid", "gas"}``, each ``(N, n)``, for the ``n`` parameter sets ``values`` (names
    of :data:`PARAMETERS`; the others from ``base``, then the Ch. 4 model)."""
    merged = [{**THESIS_MODEL, CHARGE: test.initial_pressure, **(base or {}), **v} for v in values]
    sections = model({name: np.array([m[name] for m in merged]) for name in PARAMETERS})
    strut_params = sections["strut"]
    if test.isothermal:
        strut_params["m"] = 1.0
    tau = replay(ValveField(), sections["valve_field"], {"landing/current_cmd": test.current}, test.h)
    out = replay(OleoStrut(), strut_params, {"landing/strut_displacement": test.stroke,
                                             "landing/strut_velocity": test.rate, **tau}, test.h)
    return {"fluid": out["landing/pressure_fluid"], "gas": out["landing/pressure_gas"]}


def identify_tests(tests: Iterable[Test], names: Sequence[str] = DEFAULT_PARAMS,
                   start: Mapping[str, float] | None = None, progress=None) -> dict:
    """Fit the parameters ``names`` to ``tests`` from ``start`` (default :data:`INITIAL_MODEL`; the parameters
    not fitted keep the start's values).  Returns the fit (:func:`mr_analysis.fitting.least_squares` as a dict)
    with the parameters by name, and the per-test residual RMS (Pa)."""
    tests = list(tests)
    unknown = [n for n in names if n not in PARAMETERS]
    if unknown or not names:
        raise ValueError(f"--params {','.join(names)}: unknown {', '.join(unknown) or '(none given)'}; allowed: "
                         f"{', '.join(PARAMETERS)}")
    base = {**INITIAL_MODEL, **(start or {})}
    if CHARGE in names and CHARGE not in base:
        base[CHARGE] = float(np.mean([t.initial_pressure for t in tests]))
    specs = [PARAMETERS[n] for n in names]
    measured = np.concatenate([t.measured for t in tests])

    def residuals(sets: dict[str, np.ndarray]) -> np.ndarray:
        """``(m, M)`` simulated minus measured pressures of the ``m`` parameter sets."""
        values = [{n: float(sets[n][j]) for n in names} for j in range(len(sets[names[0]]))]
        return predict(values) - measured[None, :]

    def predict(values: list[dict]) -> np.ndarray:
        # the compiled replays release the GIL: the tests run on every core
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            sims = list(pool.map(lambda test: simulate(test, values, base), tests))
        if progress:
            progress(len(values))
        return np.concatenate([part for sim in sims for part in (sim["fluid"].T, sim["gas"].T)], axis=1)

    begin = {n: max(base[n], PARAMETERS[n].least_start) for n in names}
    fit = fitting.fit(residuals, begin, {n: (s.lower, s.upper) for n, s in zip(names, specs)}, ftol=FTOL, xtol=FTOL)
    best = predict([fit.values])[0]
    rms, offset = {}, 0
    for test in tests:
        size = test.measured.size
        rms[test.name] = float(np.sqrt(np.mean((best[offset:offset + size] - measured[offset:offset + size]) ** 2)))
        offset += size
    result = fit.as_dict()
    result["tests"] = rms
    result["fixed"] = {n: base[n] for n in base if n not in names}
    result["start"] = begin
    return result


def fragment(values: Mapping[str, float]) -> dict:
    """The identified parameters as a scenario fragment: ``{section: {"ros__parameters": {...}}}``."""
    out: dict[str, dict] = {}
    for name, value in values.items():
        spec = PARAMETERS[name]
        out.setdefault(spec.section, {"ros__parameters": {}})["ros__parameters"][spec.param] = float(value)
    return out


def identify_strut(bags: Sequence[str], params: Sequence[str] | None = None, isothermal: Sequence[str] = (),
                   start: str | None = None, plot: str | None = None, out: str | None = None, align: str = "auto",
                   h: float | None = None, progress=None) -> dict:
    """The ``mrs identify strut`` verb: load the bags (those in ``isothermal`` too, simulated with m = 1), fit,
    optionally plot measured against fitted pressures and write the fragment; returns the JSON result."""
    tests = ([load_test(b, align=align, h=h) for b in bags]
             + [load_test(b, isothermal=True, align=align, h=h) for b in isothermal])
    if not tests:
        raise ValueError("mrs identify strut: give at least one bag")
    begin = _start_values(start)
    names = list(params) if params else list(DEFAULT_PARAMS)
    result = identify_tests(tests, names, begin, progress)
    values = {n: result["parameters"][n]["value"] for n in names}
    if out:
        path = pathlib.Path(out)
        if path.exists():
            raise FileExistsError(f"'{path}' exists; choose another --out or remove it")
        path.write_text("# mrs identify strut: " + ", ".join(t.name for t in tests) + "\n"
                        + yaml.safe_dump(fragment(values), sort_keys=False))
        result["fragment"] = str(path)
    if plot:
        from mr_damper_model.strut_identify_plots import plot_fit

        plot_fit(tests, {**begin, **values}, begin, plot)
        result["plot"] = str(plot)
    return result


def _start_values(start: str | None) -> dict[str, float]:
    """``--start``: ``initial`` (the thesis' first guesses, default), ``thesis`` (its identified values) or a
    scenario/fragment YAML file whose strut and valve_field sections give values."""
    if start in (None, "initial"):
        return dict(INITIAL_MODEL)
    if start == "thesis":
        return dict(THESIS_MODEL)
    path = pathlib.Path(start)
    if not path.is_file():
        raise ValueError(f"--start {start!r}: not 'initial', 'thesis' or a YAML file")
    doc = yaml.safe_load(path.read_text()) or {}
    values = dict(INITIAL_MODEL)
    for name, spec in PARAMETERS.items():
        section = (doc.get(spec.section) or {}).get("ros__parameters") or {}
        if spec.param in section:
            values[name] = float(section[spec.param])
    return values
