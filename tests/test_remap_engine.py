"""Topic remapping (``graph.remap``, as ROS remapping) and optional inputs in the offline engine: the wiring follows
the graph's names on both loops, the blocks keep their own."""

import copy

import numpy as np
import pytest
import yaml

from mr_bringup.scenario import ScenarioError, parse_scenario, resolve_path
from mr_core.block import ParameterError, check_remap
from mr_sim.dataflow import schedule_of
from mr_sim.engine import simulate
from mr_sim.graph import Graph, Node
from suspension_plant.quarter_car import QuarterCar

DURATION = 3.0


def scenario(name="quarter_car_onoff", remap=None):
    path = resolve_path(name)
    doc = yaml.safe_load(path.read_text())
    if remap is not None:
        doc["graph"]["remap"] = copy.deepcopy(remap)
    return parse_scenario(doc, path, duration=DURATION)


BOTH_ENDS = {"plant": {"plant/body_velocity": "estimator/body_velocity"},
             "controller": {"plant/body_velocity": "estimator/body_velocity"}}


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_renaming_a_link_at_both_ends_changes_nothing_but_its_name(backend):
    plain = simulate(scenario(), backend=backend)
    renamed = simulate(scenario(remap=BOTH_ENDS), backend=backend)
    assert renamed.backend == plain.backend
    assert "plant/body_velocity" not in renamed.series
    np.testing.assert_array_equal(renamed.series["estimator/body_velocity"], plain.series["plant/body_velocity"])
    for t in ("damper/current_cmd", "damper/force", "plant/body_acceleration"):
        np.testing.assert_array_equal(renamed.series[t], plain.series[t])
    assert renamed.metrics == plain.metrics
    assert renamed.frames(scenario(remap=BOTH_ENDS))["estimator/body_velocity"] == "plant"


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_rewiring_an_input_changes_the_run(backend):
    """The controller reads the wheel's velocity as its body velocity: a different law, the same plant."""
    plain = simulate(scenario(), backend=backend)
    rewired = simulate(scenario(remap={"controller": {"plant/body_velocity": "plant/wheel_velocity"}}),
                       backend=backend)
    assert not np.array_equal(rewired.series["damper/current_cmd"], plain.series["damper/current_cmd"])
    on = rewired.series["damper/current_cmd"][1:] > 0
    v_w, v_rel = rewired.series["plant/wheel_velocity"][:-1], rewired.series["damper/velocity"][:-1]
    np.testing.assert_array_equal(on, v_w * v_rel > 0)  # on/off skyhook on the wheel's velocity (alpha 0)


def test_both_loops_agree_on_a_rewired_graph():
    remap = {"controller": {"plant/body_velocity": "plant/wheel_velocity"}}
    a = simulate(scenario(remap=remap), backend="numpy")
    b = simulate(scenario(remap=remap), backend="auto")
    assert b.backend == "compiled"
    for key, value in a.metrics.items():  # to rounding, as tests/test_kernels.py compares the loops
        np.testing.assert_allclose(b.metrics[key], value, rtol=1e-9)
    np.testing.assert_allclose(b.series["damper/force"], a.series["damper/force"], rtol=0, atol=1e-6)


def test_schedule_uses_graph_names():
    sched = schedule_of(scenario(remap=BOTH_ENDS))
    assert sched.wire("controller", "plant/body_velocity") == "estimator/body_velocity"
    assert sched.wire("damper", "damper/velocity") == "damper/velocity"


@pytest.mark.parametrize("remap, message", [
    ({"controler": {"plant/body_velocity": "plant/wheel_velocity"}}, "did you mean 'controller'"),
    ({"controller": {"plant/body_velocty": "plant/wheel_velocity"}}, "did you mean 'plant/body_velocity'"),
    ({"controller": {"plant/body_velocity": "no/such_topic"}}, "allowed: a contract topic"),
    ({"controller": {"damper/force": "plant/body_velocity"}}, "allowed: a topic of the same message type"),
    ({"controller": {"damper/force_demand": "damper/force"}}, "would publish damper/force twice or read its own"),
    ({"controller": {"damper/current_cmd": "plant/body_velocity"}}, "would publish plant/body_velocity twice or read"),
    ({"controller": {"plant/body_velocity": "estimator/body_velocity"}}, "estimator/body_velocity, which no node"),
    ({"road": {"road/velocity": "plant/body_velocity"}}, "both publish plant/body_velocity"),
    ({"controller": ["plant/body_velocity"]}, "allowed: a mapping from node sections"),
])
def test_bad_remaps_are_refused_with_what_is_allowed(remap, message):
    with pytest.raises(ScenarioError, match=message.replace("(", r"\(").replace(")", r"\)")):
        scenario(remap=remap)


def test_check_remap_drops_identities():
    assert check_remap(QuarterCar, {"plant/body_velocity": "/plant/body_velocity"}) == {}
    with pytest.raises(ParameterError, match="is not a topic of quarter_car"):
        check_remap(QuarterCar, {"damper/current_cmd": "damper/current_cmd"})


def test_graph_node_checks_its_remap():
    with pytest.raises(ParameterError, match="graph node: remap"):
        Graph({"plant": Node(QuarterCar, {}, "pacer", remap={"plant/body_velocity": "bad"})}, h=1e-3, steps=1)
