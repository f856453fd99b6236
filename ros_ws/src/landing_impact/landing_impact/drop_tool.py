"""``mrs drop``: landing impacts of the passive or MR strut, by the monolithic stiff reference or the engine.

Two solvers (``solver``):

* ``"radau"`` (the default of ``mrs drop``): the drop-test plant (Sec. 3.4) and the oleo-pneumatic strut
  (Sec. 3.3) integrated as one ODE (scipy Radau, tight tolerance) from touchdown to tyre lift-off
  (:func:`landing_impact.drop_test.monolithic_reference`), several seconds a drop;
* ``"engine"``: the two blocks on the offline engine, compiled, on the exchange schedule of the ROS graph
  (:func:`landing_impact.drop_test.simulate_drops`) at :data:`ENGINE_H`, a tenth of a second a drop; drops that
  differ only in numbers run as one batch.  The ROS graph of the I-23 worst case (scenario ``landing_i23_mr``)
  is this engine run, within 0.1 % of the reference on peak force and stroke.

The MR strut uses the optimised valve of the preset (Table 3-3 for the I-23, Table 3-5 / AD57 for the LST).
"""

from __future__ import annotations

import pathlib
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from landing_impact.drop_test import (
    DROP_PRESETS,
    RECOMMENDED_H,
    DropRun,
    DropTest,
    monolithic_reference,
    simulate_drops,
)
from mr_core.block import ParameterError, resolve_params
from mr_damper_model.oleo_strut import STRUT_PRESETS

#: preset -> (valve_design preset of its MR valve, MR fluid density kg/m^3, default yield stress Pa)
MR_VALVES = {"i23": ("i23", 3290.0, 55e3), "lst": ("lst-ad57", 3290.0, 55e3)}
SUMMARY_KEYS = ("peak_force_N", "max_stroke_m", "efficiency", "dP_max_mpa", "Q_max_m3s", "duration_s")
SOLVERS = ("radau", "engine")
#: The engine's exchange step by strut (s): the MR valve plugs below its yield pressure and leaves the oil column
#: undamped, which needs 50 us (the step of scenario landing_i23_mr); the orifice damps it at
#: :data:`~landing_impact.drop_test.RECOMMENDED_H`.
ENGINE_H = {"mr": 5e-5, "passive": RECOMMENDED_H}

#: One drop: (OleoStrut parameters, DropTest parameters, yield stress in Pa).
Case = tuple[dict, dict, float]


def strut_parameters(preset: str, strut: str, gap_mm: float | None = None, cd: float | None = None,
                     bulk_gpa: float | None = None) -> dict:
    """OleoStrut parameters of a preset's passive (orifice) or MR strut."""
    if preset not in STRUT_PRESETS or preset not in DROP_PRESETS:
        allowed = ", ".join(sorted(set(DROP_PRESETS) & set(STRUT_PRESETS)))
        raise ParameterError(f"unknown preset '{preset}'; allowed: {allowed}")
    if strut not in ("mr", "passive"):
        raise ParameterError(f"strut '{strut}' is invalid; allowed: mr, passive")
    params = dict(STRUT_PRESETS[preset])
    if strut == "mr":
        from mr_damper_model.valve_design import design

        name, rho, _ = MR_VALVES[preset]
        valve = design(name).valve
        params.update(flow_element="mr_valve", rho=rho, valve_gap=float(valve.gap),
                      valve_mean_diameter=float(valve.mean_diameter),
                      valve_active_length=float(valve.active_length),
                      valve_inactive_length=float(valve.inactive_length), viscosity=float(valve.viscosity))
        if gap_mm is not None:
            params["valve_gap"] = gap_mm * 1e-3
    elif cd is not None:
        params["C_d"] = cd
    if bulk_gpa is not None:
        params["beta"] = bulk_gpa * 1e9
    return params


def drop_case(preset: str = "i23", strut: str = "mr", gap_mm=None, yield_kpa=None, sink=None, mass=None, cd=None,
              bulk_gpa=None) -> Case:
    """The strut and drop-test parameters and the yield stress (Pa) of one drop (arguments as :func:`drop`)."""
    params = strut_parameters(preset, strut, gap_mm, cd, bulk_gpa)
    plant = dict(DROP_PRESETS[preset])
    if sink is not None:
        plant["V_sink"] = sink
    if mass is not None:
        plant["m_p"] = mass
    tau_y = 0.0 if strut == "passive" else (MR_VALVES[preset][2] if yield_kpa is None else yield_kpa * 1e3)
    return params, plant, tau_y


def drop(preset: str = "i23", strut: str = "mr", gap_mm=None, yield_kpa=None, sink=None, mass=None, cd=None,
         bulk_gpa=None, solver: str = "radau", h: float | None = None) -> tuple[dict, DropRun]:
    """The summary (``SUMMARY_KEYS``) and histories of one drop; ``h`` (s): the engine's step (:data:`ENGINE_H`)."""
    case = drop_case(preset, strut, gap_mm, yield_kpa, sink, mass, cd, bulk_gpa)
    return run_drops([case], solver, ENGINE_H[strut] if h is None else h)[0]


def run_drops(cases: Sequence[Case], solver: str = "engine", h: float = ENGINE_H["mr"]) -> list[tuple[dict, DropRun]]:
    """The summary and histories of each drop of ``cases`` by ``solver`` (:data:`SOLVERS`), in their order.

    Radau solves one drop after the other.  The engine runs, at the exchange step ``h`` (s), the drops whose string
    parameters agree (flow element, compressibility, :func:`run_end`) as one batch, each drop exactly as alone.
    """
    if solver not in SOLVERS:
        raise ParameterError(f"solver '{solver}' is invalid; allowed: {', '.join(SOLVERS)}")
    if solver == "radau":
        runs = [monolithic_reference(strut, plant, tau_y=tau) for strut, plant, tau in cases]
    else:
        runs = [None] * len(cases)
        groups: dict[tuple, list[int]] = {}
        for i, (strut, plant, _) in enumerate(cases):
            both = {**strut, **plant, "end": run_end(plant)}
            groups.setdefault((tuple(sorted(both)), tuple((k, v) for k, v in sorted(both.items())
                                                          if isinstance(v, str))), []).append(i)
        for members in groups.values():
            strut = _stack([cases[i][0] for i in members])
            plant = _stack([{**cases[i][1], "end": run_end(cases[i][1])} for i in members])
            tau = _stack([{"tau_y": cases[i][2]} for i in members])["tau_y"]
            for i, run in zip(members, simulate_drops(strut, plant, h, tau)):
                runs[i] = run
    return [({k: float(run.summary[k]) for k in SUMMARY_KEYS}, run) for run in runs]


def run_end(plant: Mapping) -> str:
    """How the engine ends a drop (``DropTest`` parameter ``end``), unless ``plant`` says: at lift-off or top-out,
    whichever comes first (``"first_stroke"``), the end of the 2DOF phase of :func:`monolithic_reference`."""
    return resolve_params(DropTest.PARAMS, {"end": "first_stroke", **plant}, DropTest.NAME)["end"]


def _stack(dicts: Sequence[Mapping]) -> dict:
    """One parameter dict of a batch: each value the drops share as it is, the others as an ``(n,)`` array."""
    first = dicts[0]
    return {k: v if all(d[k] == v for d in dicts) else np.array([d[k] for d in dicts], dtype=float)
            for k, v in first.items()}


def plot_drop(run: DropRun, path: pathlib.Path, title: str) -> pathlib.Path:
    """Force/time and force/displacement of the strut (thesis Figs. 3-10 and 3-12)."""
    fig = Figure(figsize=(11, 4), layout="constrained")
    ax_t, ax_x = fig.subplots(1, 2)
    force = run.series["strut_force"] * 1e-3
    ax_t.plot(run.t, force, lw=1.2)
    ax_t.set(xlabel="time [s]", ylabel="strut force [kN]", title="(a) force / time")
    ax_x.plot(run.series["strut_displacement"] * 1e3, force, lw=1.2)
    ax_x.set(xlabel="strut stroke [mm]", ylabel="strut force [kN]", title="(b) force / displacement")
    for ax in (ax_t, ax_x):
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=110)
    return pathlib.Path(path)
