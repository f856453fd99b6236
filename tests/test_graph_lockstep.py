"""Lockstep `mrs run` equals `mrs sim` (metrics to 1e-9, bags sample by sample), composed in the graph container
and with one process per node alike (the two graphs' bags are identical)."""

import numpy as np
import pytest

from mr_analysis.bags import read_bag
from mr_bringup.scenario import load_scenario
from mr_core import topics
from mrs_testing.graph_util import NOT_QUARTER_CAR, mrs_json, needs_install

pytestmark = [needs_install, pytest.mark.graph]
DURATION = "3.0"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from mr_bringup.runner import claim_domain_id

    out = tmp_path_factory.mktemp("lockstep")
    domain, lock = claim_domain_id()
    try:
        graph = mrs_json(["run", "quarter_car_onoff", "--duration", DURATION, "--bag", str(out / "graph"),
                          "--no-plots"], domain)
        per_node = mrs_json(["run", "quarter_car_onoff", "--duration", DURATION, "--bag", str(out / "per_node"),
                             "--no-plots", "--process", "per-node"], domain)
        # the numpy loop: the nodes' own arithmetic, so the bags agree to rounding sample by sample (the
        # compiled loop's tanh may differ by 2 ulp, tests/test_kernels.py)
        offline = mrs_json(["sim", "quarter_car_onoff", "--duration", DURATION, "--bag", str(out / "sim"),
                            "--no-plots", "--backend", "numpy"], domain)
        compiled = mrs_json(["sim", "quarter_car_onoff", "--duration", DURATION, "--bag", str(out / "compiled"),
                             "--no-plots"], domain)
    finally:
        lock.close()
    assert (offline["backend"], compiled["backend"]) == ("numpy", "compiled")
    assert (graph["process"], per_node["process"]) == ("composed", "per-node")
    for key, value in offline["metrics"].items():  # the default, compiled engine gives the same metrics
        assert compiled["metrics"][key] == pytest.approx(value, rel=1e-9), key
    return graph, offline, per_node, compiled


@pytest.mark.timeout(400)
def test_metrics_equal(runs):
    graph, offline, per_node, compiled = runs
    assert graph["steps"] == offline["steps"] == per_node["steps"] == 3000
    for key, value in offline["metrics"].items():
        print(f"{key}: graph {graph['metrics'][key]!r} offline {value!r}")
        assert graph["metrics"][key] == pytest.approx(value, rel=1e-9, abs=0.0)
        # the nodes step through the blocks' compiled kernels, as the compiled engine does
        assert graph["metrics"][key] == pytest.approx(compiled["metrics"][key], rel=1e-12, abs=0.0)


@pytest.mark.timeout(400)
def test_composed_and_per_node_bags_equal_sample_by_sample(runs):
    graph, _, per_node, _ = runs
    g, p = read_bag(graph["bag"]), read_bag(per_node["bag"])
    assert set(g) == set(p)
    for topic in g:
        np.testing.assert_array_equal(g[topic][0], p[topic][0], err_msg=topic)
        np.testing.assert_array_equal(g[topic][1], p[topic][1], err_msg=topic)


@pytest.mark.timeout(400)
def test_bags_equal_sample_by_sample(runs):
    """Against the compiled engine to the kernels' rounding (the nodes step through the same kernels), against
    the numpy loop to 1e-9 of each signal's scale (numpy and the kernels round differently)."""
    graph, offline, _, compiled = runs
    g, g_types = read_bag(graph["bag"], with_types=True)
    s, s_types = read_bag(offline["bag"], with_types=True)
    c = read_bag(compiled["bag"])
    contract = set(load_scenario("quarter_car_onoff").topics()) | {"clock"}
    assert contract == {t for t in topics.TOPICS if not t.startswith(NOT_QUARTER_CAR)} | {"clock"}
    assert set(s) == contract
    assert set(g) == contract
    for topic in contract:
        assert g_types[topic] == s_types[topic] == topics.msg_type("/" + topic)
        tg, vg = g[topic]
        ts, vs = s[topic]
        assert len(vg) == len(vs) == 3001, topic  # every step present, t0 included
        np.testing.assert_array_equal(tg, ts)
        scale = max(np.abs(vs).max(), 1e-300)
        np.testing.assert_allclose(vg, c[topic][1], rtol=1e-12, atol=1e-12 * scale, err_msg=topic)
        np.testing.assert_allclose(vg, vs, rtol=1e-9, atol=1e-9 * scale, err_msg=topic)
    assert g_types["diagnostics"] == topics.DIAGNOSTICS  # the graph also records /diagnostics
    np.testing.assert_allclose(g["clock"][1], np.arange(3001) * 1e-3, rtol=0, atol=1e-12)
