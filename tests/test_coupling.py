"""Coupling without an artificial delay (DESIGN 4, mr_sim.dataflow): the damper answers within the step.

* The passive SDOF of ``sdof_passive`` (115 kg, 113.5 kN/m, viscous 2 kNs/m, h = 1 ms), recorded to a bag by
  ``mrs sim``: its body-over-base acceleration transmissibility by the project's H1 estimator
  (:func:`mr_analysis.transfer.frequency_response`) is within 2 % of the closed form
  (C s + K) / (M s^2 + C s + K) at every line over 1-20 Hz.  (The old schedule, the force one step late and
  the acceleration with the previous step's force, gave +17 % at 20 Hz.)
* ``controller.compute_delay_steps``: 1 (the default) keeps the digital controller's one step of computation
  delay and needs no token; 0 makes it direct-feedthrough, and the schedule puts the token of the loop
  controller -> actuator -> controller on the force feedback ``damper/force``; it says so in ``mrs sim``'s
  output, and the lockstep graph (composed and one process per node) equals ``mrs sim`` sample by sample.
"""

import pathlib

import numpy as np
import pytest
import yaml

from mr_analysis.bags import read_bag
from mr_analysis.transfer import analytic_sdof_transmissibility, frequency_response
from mr_bringup.scenario import load_scenario, resolve_path
from mr_sim.dataflow import schedule_of
from mr_sim.engine import simulate
from mrs_testing.graph_util import mrs_json, needs_install

SKIP_S = 2.0


@pytest.mark.timeout(300)
def test_passive_sdof_transmissibility_from_a_bag_within_2_percent(tmp_path, domain):
    out = mrs_json(["sim", "sdof_passive", "--bag", str(tmp_path / "sdof"), "--no-plots"], domain)
    assert "damper(damper/force)" in out["exchange"]
    series = read_bag(out["bag"])
    t, v_base = series["road/velocity"]
    _, a_body = series["plant/body_acceleration"]
    h = float(np.median(np.diff(t)))
    assert h == pytest.approx(1e-3)
    start = int(round(SKIP_S / h))
    fr = frequency_response(np.gradient(v_base, h)[start:], a_body[start:], h)
    band = (fr.f >= 1.0) & (fr.f <= 20.0)
    params = load_scenario("sdof_passive").nodes
    M, K = 115.0, 113.5e3  # the mass_isolator defaults (Sec. 5.5.1)
    assert "M" not in params["plant"].params and "K_iso" not in params["plant"].params
    closed = np.abs(analytic_sdof_transmissibility(fr.f[band], M, K, params["damper"].params["C_p"]))
    error = np.abs(fr.h1[band]) / closed - 1.0
    worst = int(np.argmax(np.abs(error)))
    print(f"transmissibility vs closed form over 1-20 Hz: worst {100 * error[worst]:+.2f} % at {fr.f[band][worst]:.2f} "
          f"Hz, {100 * error[-1]:+.2f} % at 20 Hz; coherence >= {fr.coherence[band].min():.4f}")
    assert np.all(np.abs(error) < 0.02)
    assert abs(error[-1]) < 0.015  # the sampled model's own error at 20 Hz (1.2 %; 0.3 % at h = 0.25 ms)


def _with_delay(name: str, delay: int, directory: pathlib.Path, duration: float) -> pathlib.Path:
    """A copy of the shipped scenario ``name`` with ``controller.compute_delay_steps: delay``."""
    doc = yaml.safe_load(resolve_path(name).read_text())
    doc["graph"]["duration"] = duration
    doc["graph"]["analysis"] = {"skip_s": min(2.0, duration / 4)}
    doc["controller"]["ros__parameters"]["compute_delay_steps"] = delay
    path = directory / f"{name}_delay{delay}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize("delay", [0, 1])
def test_compute_delay_steps_in_the_engine(tmp_path, delay):
    """Ideal semi-active skyhook on the ideal actuator (direct-feedthrough: F_k = F_d,k): with delay 1 the demand
    of step k+1 comes from the measurements of step k; with 0 from those of step k, the force read one step late."""
    scenario = load_scenario(str(_with_delay("sdof_ideal_semiactive_skyhook", delay, tmp_path, 2.0)))
    schedule = schedule_of(scenario)
    s = simulate(scenario, backend="numpy").series
    force, demand = s["damper/force"], s["damper/force_demand"]
    np.testing.assert_array_equal(force, demand)  # the ideal actuator delivers the demand at once
    v_c, v_rel = s["plant/body_velocity"], s["damper/velocity"]
    D = scenario.nodes["controller"].params.get("D", 3000.0)
    law = np.where(v_c * v_rel > 0.0, D * v_c, 0.0)  # Eq. 5-6/5-7: F = D v_c when dissipative, else 0
    if delay == 1:
        assert schedule.tokens == ()
        np.testing.assert_allclose(demand[1:], law[:-1], rtol=1e-12, atol=1e-9)
    else:
        (token,) = schedule.tokens
        assert (token.publisher, token.topic, token.reader) == ("damper", "damper/force", "controller")
        assert "token on damper/force (damper -> controller)" in schedule.describe()
        np.testing.assert_allclose(demand, law, rtol=1e-12, atol=1e-9)
    assert np.all(np.isfinite(force)) and np.abs(force).max() > 10.0


@needs_install
@pytest.mark.graph
@pytest.mark.timeout(400)
def test_feedthrough_controller_lockstep_graph_equals_sim(tmp_path, domain):
    """compute_delay_steps 0: the token reaches the controller node (``lockstep.tokens``) and the lockstep bags,
    composed and one process per node, equal ``mrs sim`` (numpy loop) sample by sample."""
    path = str(_with_delay("sdof_ideal_semiactive_skyhook", 0, tmp_path, 0.5))
    sim = mrs_json(["sim", path, "--bag", str(tmp_path / "sim"), "--no-plots", "--backend", "numpy"], domain)
    assert "token on damper/force (damper -> controller)" in sim["exchange"]
    reference = read_bag(sim["bag"])
    for process in ("composed", "per-node"):
        run = mrs_json(["run", path, "--bag", str(tmp_path / process), "--no-plots", "--process", process], domain)
        assert run["exchange"] == sim["exchange"]
        bag = read_bag(run["bag"])
        assert set(bag) == set(reference)
        for topic, (t, values) in reference.items():
            np.testing.assert_array_equal(bag[topic][0], t, err_msg=f"{process}: {topic}")
            np.testing.assert_allclose(bag[topic][1], values, rtol=1e-12, atol=1e-12 * np.abs(values).max(),
                                       err_msg=f"{process}: {topic}")
