"""The compiled engine (numba kernels, mr_sim.compiled_loop) against the numpy blocks it mirrors."""

import os
import subprocess
import sys

import numpy as np
import pytest

from mr_bringup.scenario import load_scenario, scenario_names
from mr_core import kernels
from mr_sim.dataflow import schedule_of
from mr_sim.engine import build_blocks, simulate

pytestmark = pytest.mark.skipif(not kernels.ENABLED, reason="numba is not importable or MRS_NUMBA=0")

#: Shipped scenarios whose every block has a kernel (the rest must fall back to numpy).
COMPILED = sorted(n for n in scenario_names() if n.startswith(("quarter_car_", "sdof_")))


def _relative_error(a: dict, b: dict) -> float:
    assert a.keys() == b.keys()
    return max(float(np.max(np.abs(a[t] - b[t])) / max(np.max(np.abs(b[t])), 1e-300)) for t in b)


@pytest.mark.parametrize("name", COMPILED)
def test_compiled_equals_numpy(name):
    scenario = load_scenario(name, duration=3.0)
    fast, ref = simulate(scenario), simulate(scenario, backend="numpy")
    assert (fast.backend, ref.backend) == ("compiled", "numpy")
    assert fast.steps == ref.steps
    assert _relative_error(fast.series, ref.series) < 1e-9
    for key, value in ref.metrics.items():
        assert fast.metrics[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key


def test_compiled_batch_equals_numpy_batch():
    """A sweep over damper, controller and plant parameters at once, histories and streamed metrics."""
    scenario = load_scenario("quarter_car_onoff", duration=3.0)
    batch = {"controller": {"I_max": np.array([0.05, 0.2, 0.5]), "alpha": np.array([0.0, 0.3, 0.6])},
             "damper": {"tau": np.array([1e-3, 3e-3, 5e-3])}, "plant": {"M_c": np.array([250.0, 300.0, 400.0])}}
    keep = ["damper/force", "plant/body_acceleration", "damper/current_cmd"]
    fast, ref = (simulate(scenario, batch=batch, keep=keep, backend=b) for b in ("auto", "numpy"))
    assert fast.backend == "compiled" and fast.series["damper/force"].shape == (3001, 3)
    assert _relative_error(fast.series, ref.series) < 1e-9
    for key, value in ref.metrics.items():
        np.testing.assert_allclose(fast.metrics[key], value, rtol=1e-9)
    assert len(set(np.round(ref.metrics["rms_body_acc"], 6))) == 3  # the batch elements really differ


def test_compiled_batch_elements_equal_single_runs():
    """Each element of a compiled batch is exactly its own single run (no cross-talk between elements).

    Force-generator control switches on the sign of the measured force, so a 2-ulp difference between
    numpy's vectorised tanh and the scalar one can flip a switching instant; the compiled batch is
    compared with compiled single runs (each equal to numpy to 1e-12, test_compiled_equals_numpy).
    """
    scenario = load_scenario("quarter_car_linearised_modified_skyhook", duration=2.0)
    batch = {"controller": {"D": np.array([1000.0, 3000.0, 6000.0]), "alpha": np.array([0.0, 0.3, 1.0])},
             "damper": {"tau": np.array([1e-3, 3e-3, 5e-3])}, "plant": {"M_c": np.array([250.0, 300.0, 400.0])}}
    keep = ["damper/force", "damper/current_cmd", "plant/body_acceleration"]
    fast = simulate(scenario, batch=batch, keep=keep)
    for i in range(3):
        one = simulate(scenario, batch={n: {p: v[i:i + 1] for p, v in d.items()} for n, d in batch.items()}, keep=keep)
        assert one.backend == "compiled"
        for t in keep:
            np.testing.assert_array_equal(fast.series[t][:, i], one.series[t])


def test_block_state_continues_with_numpy_step():
    """After a compiled run every block's state is where the numpy steps would have left it."""
    from mr_sim import compiled_loop
    from mr_sim.metrics import StreamingMetrics

    scenario = load_scenario("quarter_car_onoff", duration=3.0)
    h = scenario.h
    blocks, bus, n = build_blocks(scenario)
    schedule = schedule_of(scenario)
    metrics = StreamingMetrics(h, 0.0, n, topics=bus)
    series = compiled_loop.run(blocks, schedule, compiled_loop.kernels_of(blocks, schedule, h), bus, n, 500, h, metrics,
                               list(bus))
    assert metrics.count == 501
    fast = {}
    for block in blocks.values():  # step 500 -> 501 with the numpy steps, from the compiled states
        fast.update(block.step({t: series[t][500] for t in block.INPUTS if t in series}, h))  # optional: absent
    ref = simulate(scenario, keep=list(bus), backend="numpy").series
    assert _relative_error({t: np.asarray(v).reshape(-1) for t, v in fast.items()},
                           {t: ref[t][501:502] for t in fast}) < 1e-9


def test_disabled_numba_runs_numpy_with_same_numbers():
    """MRS_NUMBA=0 selects the numpy loop everywhere; the metrics agree with the compiled run."""
    code = ("from mr_sim.engine import simulate; from mr_bringup.scenario import load_scenario;"
            "r = simulate(load_scenario('quarter_car_onoff', duration=2.0), keep=None);"
            "print(r.backend, repr(r.metrics['rms_body_acc']))")
    out = subprocess.run([sys.executable, "-c", code], env={**os.environ, "MRS_NUMBA": "0"}, capture_output=True,
                         text=True, check=True, timeout=120).stdout.split()
    fast = simulate(load_scenario("quarter_car_onoff", duration=2.0), keep=None)
    assert out[0] == "numpy"
    assert float(out[1]) == pytest.approx(fast.metrics["rms_body_acc"], rel=1e-9)


def test_fallbacks_to_numpy():
    """Blocks without kernels, an observer, or a forced backend all run the numpy loop."""
    hils = load_scenario("hils_sdof_model", duration=3.0)  # virtual-sensor delays: no compiled controller
    assert simulate(hils, keep=None).backend == "numpy"
    onoff = load_scenario("quarter_car_onoff", duration=3.0)
    seen = []
    assert simulate(onoff, keep=None, observe=lambda k, bus: seen.append(k)).backend == "numpy"
    assert seen[-1] == 3000
    assert simulate(onoff, keep=None, backend="numpy").kernel_nodes == ()
    with pytest.raises(ValueError, match="backend"):
        simulate(onoff, backend="cuda")
    with pytest.raises(ValueError, match="unknown topic"):
        simulate(onoff, keep=["plant/no_such_topic"])


def test_a_pacer_with_run_flags_ends_the_compiled_loop():
    """The drop test ends the run at lift-off (``finished``) and exposes its run flags, so its graph runs compiled:
    to the same last step, with the same histories bit for bit, as the Python loop firing the same kernels."""
    landing = load_scenario("landing_i23_mr")
    compiled, observed = simulate(landing), simulate(landing, observe=lambda k, bus: None)
    assert compiled.backend == "compiled" and set(observed.kernel_nodes) == set(landing.nodes)
    assert compiled.steps == observed.steps < landing.steps
    assert compiled.series["landing/tyre_contact"][-1] == 0.0 == observed.series["landing/tyre_contact"][-1]
    assert compiled.series.keys() == observed.series.keys()
    for t, v in observed.series.items():
        np.testing.assert_array_equal(compiled.series[t], v, err_msg=t)
    assert compiled.metrics == observed.metrics


def test_python_loop_fires_blocks_with_kernels_compiled():
    """The Python loop (an observer; a block without a kernel) fires every block that has kernels through them:
    with an observer it is the compiled loop, exactly; beside the numpy controller of the HILS graph it is the
    numpy loop to rounding."""
    onoff = load_scenario("quarter_car_onoff", duration=2.0)
    compiled, observed = simulate(onoff), simulate(onoff, observe=lambda k, bus: None)
    assert set(observed.kernel_nodes) == set(onoff.nodes) and compiled.backend == "compiled"
    for t, v in compiled.series.items():
        np.testing.assert_array_equal(observed.series[t], v, err_msg=t)
    hils = load_scenario("hils_sdof_model", duration=2.0)
    mixed, ref = simulate(hils), simulate(hils, backend="numpy")
    assert "controller" not in mixed.kernel_nodes and {"plant", "damper"} <= set(mixed.kernel_nodes)
    assert _relative_error(mixed.series, ref.series) < 1e-9
