"""Every compiled kernel computes what its block's numpy ``step`` computes (the kernel contract).

Checked for every block class in the packages' model registries (``<package>/models.py``) that
implements ``kernel``, in every mode of its string parameters with choices (so every controller
strategy), with random valid parameters (the defaults scaled by up to 2 either way within their
ranges or, for a default of 0, a point of a 1000-step grid over the range; per batch element where
batchable), a random batch size of 1 to 8, a random step and random finite inputs of plausible
magnitude (or, where a block needs inputs consistent with each other, drawn by its hint in
:data:`INPUT_HINTS`):

* two blocks reset alike are advanced a few steps, one by ``output`` (its direct-feedthrough
  outputs, if any) and ``step``, the other by its output and step kernels' compiled functions on
  float64 contiguous ``(n,)`` arrays, the way the compiled loop and the node runtime call them; the
  outputs agree to rounding at every step;
* the compiled block then goes on with ``step``: its next outputs and every array of its state agree
  with the numpy block's, so a compiled run leaves the block where the numpy steps would have;
* sources (no inputs) start anywhere in their record, also just before its end (wrap or hold).

A block may have no kernel only in the configurations declared in :data:`WITHOUT_KERNEL`; those
combinations are skipped with the declared reason.
"""

from __future__ import annotations

import importlib
import math
import pathlib
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, reject, settings
from hypothesis import strategies as st

from mr_controllers.controller import Controller
from mr_core import kernels
from mr_core.block import Block, ParameterError

pytestmark = pytest.mark.skipif(not kernels.ENABLED, reason="numba is not importable or MRS_NUMBA=0")

SRC = pathlib.Path(__file__).resolve().parents[1] / "ros_ws" / "src"
RTOL = 1e-9
#: Absolute tolerance as a fraction of the largest magnitude of the compared signal (cancellation).
ATOL = 1e-12
#: Input magnitudes by topic (inputs are drawn in [-scale, scale]); other topics get 1.
SCALES = {"damper/displacement": 0.02, "damper/velocity": 1.0, "damper/current_cmd": 2.5, "damper/force": 3000.0,
          "damper/force_demand": 3000.0, "plant/body_velocity": 1.0, "plant/wheel_velocity": 1.0,
          "road/displacement": 0.05, "road/velocity": 1.0, "landing/strut_force": 2e4,
          "estimator/sensor_fault": 1.0, "plant/body_acceleration": 5.0, "plant/suspension_travel": 0.05,
          "sensors/body_imu": 15.0, "sensors/suspension_travel": 0.05}
#: Blocks the registries must expose with a kernel (more are picked up as they appear).
EXPECTED = {"Controller", "MRDamper", "ViscousDamper", "IdealActuator", "QuarterCar", "MassIsolator",
            "MassIsolatorCh6", "PsdRoad", "FilteredNoise", "CsvReplay", "OleoStrut", "DropTest",
            "YieldStressController", "CarreraDamper", "ValveField"}
#: Further modes of blocks whose kind depends on a numeric parameter: each is checked with every string mode.
EXTRA_MODES = {Controller: ({"compute_delay_steps": 0},)}
#: Configurations in which a block legitimately has no kernel: parameters and the reason.
WITHOUT_KERNEL = {
    Controller: ({"sensor_delay_s": 0.002, "command_delay_s": 0.003},
                 "virtual-sensor delays (HILS): the delay lines stay numpy and only the law is compiled"),
}


def registered_blocks() -> set[type[Block]]:
    """Every block class of the packages' registries: any (nested) dict of blocks in ``<package>.models``."""
    found: set[type[Block]] = set()

    def collect(value) -> None:
        if isinstance(value, dict):
            for item in value.values():
                collect(item)
        elif isinstance(value, type) and issubclass(value, Block):
            found.add(value)

    for path in sorted(SRC.glob("*/*/models.py")):
        if path.parent.name == path.parent.parent.name:
            collect(vars(importlib.import_module(f"{path.parent.name}.models")))
    return found


KERNEL_BLOCKS = sorted((cls for cls in registered_blocks() if cls.kernel is not Block.kernel),
                       key=lambda cls: cls.__name__)


def modes(cls: type[Block]) -> list[dict]:
    """One assignment per choice of each string parameter with choices (e.g. every strategy), or ``[{}]``."""
    return [{s.name: c} for s in cls.PARAMS if s.kind == "str" for c in s.choices] or [{}]


def cases() -> list:
    """``(block class, fixed parameters, reason it may have no kernel)`` for every block and mode; the
    declared kernel-less parameters are held at their defaults except in their own combination."""
    out = []
    for cls in KERNEL_BLOCKS:
        declared, reason = WITHOUT_KERNEL.get(cls, ({}, ""))
        defaults = {s.name: s.default for s in cls.PARAMS if s.name in declared}
        for mode in [{**m, **x} for m in modes(cls) for x in ({}, *EXTRA_MODES.get(cls, ()))]:
            name = cls.__name__ + "".join(f"-{k}={v}" for k, v in mode.items())
            out.append(pytest.param(cls, {**mode, **defaults}, None, id=name))
            if declared:
                out.append(pytest.param(cls, {**mode, **declared}, reason, id=f"{name}-no_kernel"))
    return out


CASES = cases()


# ------------------------------------------------------------------ parameters and inputs
def number(spec) -> st.SearchStrategy:
    """Values of a numeric parameter: the default scaled by 2^[-1, 1] within the range or, for a default of 0,
    a point of a 1000-step grid over the (finite) range, 0 included."""
    lo = -math.inf if spec.lo is None else spec.lo
    hi = math.inf if spec.hi is None else spec.hi
    if spec.default:
        values = st.floats(-1.0, 1.0).map(lambda u: min(max(spec.default * 2.0**u, lo), hi))
    elif math.isfinite(lo) and math.isfinite(hi):
        values = st.one_of(st.just(0.0), st.integers(0, 1000).map(lambda k: lo + k * (hi - lo) / 1000))
    else:
        values = st.just(float(spec.default))
    if spec.kind == "int":
        values = values.map(lambda v: int(min(max(round(v), math.ceil(lo)), math.floor(hi))))
    return values


def draw_value(draw, spec, n: int):
    """A valid value of ``spec``: a choice, a flag, or a number (an ``(n,)`` array of them, sometimes, if batchable)."""
    if spec.kind == "str":
        return draw(st.sampled_from(spec.choices)) if spec.choices else spec.default
    if spec.kind == "bool":
        return draw(st.booleans())
    if spec.batchable and draw(st.booleans()):
        return np.array(draw(st.lists(number(spec), min_size=n, max_size=n)), dtype=float)
    return draw(number(spec))


def short_record(low: float, high: float):
    """Hint: a record of ``low`` to ``high`` s (quick to generate); ``1 / low`` stays below the drawn lower band
    edge, so the band remains valid."""
    return lambda draw, params, workdir: {"record_length_s": draw(st.floats(low, high))}


def road(draw, params, workdir) -> dict:
    """Hint for the PSD road: a short record; positive Eq. 5-14 constants when the profile is custom."""
    out = short_record(20.0, 40.0)(draw, params, workdir)
    if params["profile"] == "custom":
        out.update(C=draw(st.floats(1e-8, 1e-5)), w=draw(st.floats(1.5, 3.5)), speed_mph=draw(st.floats(10.0, 80.0)))
    return out


def csv_record(draw, params, workdir) -> dict:
    """Hint for the CSV replay: a file of 3 to 8 rows, on the step grid or not, with or without velocities, so that
    a run reaches its end (the hold)."""
    dt, rows = params["dt"], draw(st.integers(3, 8))
    if draw(st.booleans()):
        t = dt * np.arange(rows)
    else:
        t = np.cumsum([0.0] + draw(st.lists(st.floats(0.6, 2.0), min_size=rows - 1, max_size=rows - 1))) * dt
    columns = {"t": t + draw(st.floats(0.0, 1.0))}
    for name in ("displacement", "velocity")[:1 + draw(st.booleans())]:
        columns[name] = np.array(draw(st.lists(st.floats(-0.05, 0.05), min_size=rows, max_size=rows)))
    with tempfile.NamedTemporaryFile("w", suffix=".csv", dir=workdir, delete=False) as handle:
        np.savetxt(handle, np.column_stack(list(columns.values())), fmt="%.17g", delimiter=",",
                   header=",".join(columns), comments="")
    return {"path": handle.name}


#: Parameter hints by block NAME: ``hint(draw, params, workdir) -> overrides`` where the generic draw cannot know.
HINTS = {"road": road, "filtered_noise": short_record(4.0, 8.0), "csv": csv_record}
#: Record length in samples of record sources, so that a run can start just before the record's end.
RECORD_SAMPLES = {name: lambda p: round(p["record_length_s"] / p["dt"]) for name in ("road", "filtered_noise")}


def draw_params(draw, cls, fixed: dict, n: int, workdir) -> dict:
    """``fixed``, every other parameter drawn by :func:`draw_value`, then the block's hint."""
    params = {**{s.name: draw_value(draw, s, n) for s in cls.PARAMS if s.name not in fixed}, **fixed}
    hint = HINTS.get(cls.NAME)
    return {**params, **hint(draw, params, workdir)} if hint else params


def draw_skip(draw, cls, params: dict) -> int:
    """Samples a source skips before the comparison: a few or, for a record source, up to just before its end."""
    near = draw(st.integers(0, 12))
    samples = RECORD_SAMPLES.get(cls.NAME)
    if samples and draw(st.booleans()):
        return max(samples(params) - near, 0)
    return near


def strut_stroke(draw, params: dict, n: int, steps: int, h: float) -> list[dict]:
    """Input hint for the oleo-pneumatic strut: a stroke in ``[0, x_max]``, ``x_max`` a quarter of the shortest
    chamber 2 (``v_20 / a_2i``) and gas column (``v_a0 / a_2o``), at rates of -2 to 4 m/s that keep it there, each
    displacement the previous one advanced by its rate within 10 % (the mismatch a plant integrator makes: the
    strut's no-time-to-flow jump); yield stresses of -20 to 100 kPa (the negative ones clipped to 0).  Independent
    draws in a range would empty a chamber or squeeze the gas out (negative volumes and pressures).  Values are
    points of 1000-step grids: a drop across the valve below about 1e-154 Pa (from a stroke rate like 1e-170 m/s)
    underflows the Buckingham flow's ``P^2`` to 0/0, in ``mr_valve`` and the kernel alike."""
    x_max = 0.25 * float(np.min(np.minimum(np.asarray(params["v_20"]) / np.asarray(params["a_2i"]),
                                           np.asarray(params["v_a0"]) / np.asarray(params["a_2o"]))))

    def column(lo, hi):
        return lo + np.array(draw(st.lists(st.integers(0, 1000), min_size=n, max_size=n))) * ((hi - lo) / 1000)

    x, out = column(0.0, x_max), []
    for _ in range(steps):
        lo, hi = np.maximum(-2.0, -x / h), np.minimum(4.0, (x_max - x) / h)
        out.append({"landing/strut_displacement": x, "landing/strut_velocity": column(lo, hi),
                    "landing/yield_stress_cmd": column(-2e4, 1e5)})
        x = np.clip(x + out[-1]["landing/strut_velocity"] * h * (1.0 + column(-0.1, 0.1)), 0.0, x_max)
    return out


#: Input hints by block NAME: ``hint(draw, params, n, steps, h) -> [inputs of each step]`` where inputs drawn
#: independently in the ranges of :data:`SCALES` are not physically valid.
INPUT_HINTS = {"oleo_strut": strut_stroke}


def draw_inputs(draw, cls, n: int, steps: int, params: dict, h: float) -> list[dict]:
    """``steps`` input dicts of finite ``(n,)`` float64 arrays: by the block's hint, or in [-scale, scale] per topic."""
    hint = INPUT_HINTS.get(cls.NAME)
    if hint:
        return hint(draw, params, n, steps, h)

    def one(topic):
        scale = SCALES.get(topic, 1.0)
        values = draw(st.lists(st.floats(-scale, scale, allow_nan=False), min_size=n, max_size=n))
        return np.array(values, dtype=float)
    return [{t: one(t) for t in cls.INPUTS} for _ in range(steps)]


# ------------------------------------------------------------------ comparison
def assert_close(got, want, what: str) -> None:
    """``got`` equals ``want`` to rounding: ``RTOL`` relative, ``ATOL`` of the signal's scale absolute."""
    got, want = np.asarray(got), np.asarray(want)
    if want.dtype.kind != "f":
        np.testing.assert_array_equal(got, want, err_msg=what)
        return
    scale = float(np.nanmax(np.abs(want), initial=0.0))  # NaN where a state has "none" yet (a fault time)
    np.testing.assert_allclose(got, want, rtol=RTOL, atol=ATOL * scale, err_msg=what)


def state_arrays(block: Block) -> dict[str, np.ndarray]:
    """The block's arrays by attribute path: attributes and arrays held in attribute dicts, tuples and lists."""
    out = {}

    def walk(path: str, value) -> None:
        if isinstance(value, np.ndarray):
            out[path] = value
        elif isinstance(value, dict):
            for key, item in value.items():
                walk(f"{path}[{key!r}]", item)
        elif isinstance(value, (tuple, list)):
            for i, item in enumerate(value):
                walk(f"{path}[{i}]", item)

    for name, value in vars(block).items():
        walk(name, value)
    return out


def check_kernel(numpy_block: Block, compiled_block: Block, kernel: kernels.Kernel, h: float,
                 inputs: list[dict]) -> None:
    """Step ``numpy_block`` with ``step`` and ``compiled_block`` with ``kernel`` through all but the last of
    ``inputs``, then both with ``step`` through the last; outputs and state must agree."""
    cls, n = type(numpy_block), numpy_block.n
    feedthrough = numpy_block.feedthrough
    sampled = tuple(t for t in cls.OUTPUTS if t not in feedthrough)
    out_kernel = compiled_block.output_kernel(h) if feedthrough else None
    if feedthrough:
        assert out_kernel is not None, f"{cls.__name__} has feedthrough outputs {feedthrough} but no output kernel"
    fn = kernel.fn.compiled
    ins = tuple(np.zeros(n) for _ in cls.INPUTS)
    outs = tuple(np.zeros(n) for _ in sampled)
    now = tuple(np.zeros(n) for _ in feedthrough)
    for k, u in enumerate(inputs[:-1]):
        for arr, topic in zip(ins, cls.INPUTS):
            arr[:] = u[topic]
        if feedthrough:
            want_now = numpy_block.output(u, h)
            assert set(want_now) == set(feedthrough)
            out_kernel.fn.compiled(out_kernel.state, ins, now, h)
            for topic, got in zip(feedthrough, now):
                assert_close(got, np.broadcast_to(want_now[topic], (n,)), f"output {k}, {topic}")
        want = numpy_block.step(u, h)
        fn(kernel.state, ins, outs, h)
        assert set(want) == set(sampled)
        for topic, got in zip(sampled, outs):
            assert_close(got, np.broadcast_to(want[topic], (n,)), f"step {k}, {topic}")
    want, got = numpy_block.exchange(inputs[-1], h), compiled_block.exchange(inputs[-1], h)
    for topic in cls.OUTPUTS:
        assert_close(np.broadcast_to(got[topic], (n,)), np.broadcast_to(want[topic], (n,)),
                     f"numpy step after the compiled steps, {topic}")
    want_state, got_state = state_arrays(numpy_block), state_arrays(compiled_block)
    assert got_state.keys() == want_state.keys()
    for path, value in want_state.items():
        assert_close(got_state[path], value, f"state {path}")


def reset_pair(cls, params: dict, n: int, h: float, skip: int) -> tuple[Block, Block]:
    """Two blocks reset alike (sources then skip ``skip`` samples); hypothesis rejects invalid parameter sets."""
    pair = cls(), cls()
    for block in pair:
        try:
            block.reset(params, n)
        except ParameterError:
            reject()
        if skip:
            block.skip(skip, h)
    return pair


# ------------------------------------------------------------------ tests
@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> pathlib.Path:
    return tmp_path_factory.mktemp("kernel_contract")


def test_registries_expose_the_kernel_blocks():
    """Discovery finds the known kernel blocks, and the cases cover every controller strategy."""
    assert EXPECTED <= {cls.__name__ for cls in KERNEL_BLOCKS}
    (strategy,) = (s for s in Controller.PARAMS if s.name == "strategy")
    compared = {p.values[1]["strategy"] for p in CASES if p.values[0] is Controller and p.values[2] is None}
    assert compared == set(strategy.choices)
    delayed = {p.values[1].get("compute_delay_steps", 1) for p in CASES if p.values[0] is Controller}
    assert delayed == {0, 1}
    assert {"linearised", "open_loop"} <= compared


@pytest.mark.parametrize(("cls", "fixed", "no_kernel"), CASES)
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data())
def test_kernel_matches_numpy_step(cls, fixed, no_kernel, workdir, data):
    draw = data.draw
    n = draw(st.integers(1, 8), label="batch")
    params = draw_params(draw, cls, fixed, n, workdir)
    h = params.get("dt") or draw(st.floats(1e-4, 5e-3), label="h")
    skip = 0 if cls.INPUTS else draw_skip(draw, cls, params)
    numpy_block, compiled_block = reset_pair(cls, params, n, h, skip)
    kernel = compiled_block.kernel(h)
    if kernel is None:
        if no_kernel:
            pytest.skip(f"{cls.__name__} has no kernel: {no_kernel}")
        pytest.fail(f"{cls.__name__}.kernel({h}) is None for {params}")
    inputs = draw_inputs(draw, cls, n, draw(st.integers(1, 6), label="steps") + 1, params, h)
    check_kernel(numpy_block, compiled_block, kernel, h, inputs)


@pytest.mark.parametrize("params", [
    {"strategy": "linearised", "alpha": 0.7, "D": [800.0, 3000.0, 9000.0], "G": 0.002, "B": [0.0, 0.6, 2.0],
     "I_max": [0.5, 1.0, 2.0]},
    {"strategy": "open_loop", "I_ol": [0.0, 0.35, 2.0], "alpha": 0.4},
], ids=["linearised", "open_loop"])
def test_linearised_and_open_loop_kernels(params):
    """The two branches off the skyhook reference velocity: F_d = D v_rel whatever alpha is, and I = I_ol."""
    rng = np.random.default_rng(5)
    params = {k: np.array(v) if isinstance(v, list) else v for k, v in params.items()}
    inputs = [{t: rng.normal(0.0, SCALES[t], 3) for t in Controller.INPUTS} for _ in range(8)]
    inputs[0]["damper/velocity"][:] = 0.0  # not dissipative: no current
    numpy_block, compiled_block = reset_pair(Controller, params, 3, 1e-3, 0)
    check_kernel(numpy_block, compiled_block, compiled_block.kernel(1e-3), 1e-3, inputs)
