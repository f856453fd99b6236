"""The engine runs any graph of blocks: wiring by topic name, the pacer's ``finished`` ends the run, an input
that nothing publishes is refused by name (toy blocks here: the engine knows no model package)."""

import numpy as np
import pytest

from mr_core.block import Block, ParameterError, ParamSpec, column
from mr_sim import engine
from mr_sim.graph import Graph, Node


class Fall(Block):
    """A mass falling under gravity against a force: x' = v, v' = -g + F / m; finished once x < floor."""

    NAME = "fall"
    INPUTS = ("damper/force",)
    OUTPUTS = ("damper/displacement", "damper/velocity")
    PARAMS = (ParamSpec("m", 1.0, "mass", "kg", 1e-3, 1e3), ParamSpec("floor", -1.0, "end of the run", "m", -1e3, 0.0))

    def _reset(self, params, n):
        self.x, self.v = np.zeros(n), np.zeros(n)
        return {"damper/displacement": self.x.copy(), "damper/velocity": self.v.copy()}

    @property
    def finished(self) -> bool:
        return bool(np.all(self.x < self.params["floor"]))

    def step(self, inputs, h):
        self.x = self.x + h * self.v
        self.v = self.v + h * (-9.81 + inputs["damper/force"] / self.params["m"])
        return {"damper/displacement": self.x.copy(), "damper/velocity": self.v.copy()}


class Drag(Block):
    """F = -c v."""

    NAME = "drag"
    INPUTS = ("damper/velocity",)
    OUTPUTS = ("damper/force",)
    PARAMS = (ParamSpec("c", 0.0, "drag coefficient", "N s/m", 0.0, 1e3),)

    def _reset(self, params, n):
        return {"damper/force": np.zeros(n)}

    def step(self, inputs, h):
        return {"damper/force": -column(self.params["c"], np.size(inputs["damper/velocity"]))
                * inputs["damper/velocity"]}


def test_toy_graph_runs_to_the_pacers_end():
    graph = Graph({"plant": Node(Fall, {"floor": -0.5}, "pacer"), "drag": Node(Drag, {"c": 0.0})}, h=1e-3,
                  steps=10_000)
    result = engine.simulate(graph)
    t = result.steps * 1e-3
    assert result.backend == "numpy" and 0.5 * 9.81 * (t - 2e-3) ** 2 < 0.5 < 0.5 * 9.81 * t ** 2  # free fall
    assert result.series["damper/force"].max() == 0.0


def test_batch_of_drag_coefficients():
    graph = Graph({"plant": Node(Fall, {}, "pacer"), "drag": Node(Drag)}, h=1e-3, steps=2000)
    result = engine.simulate(graph, batch={"drag": {"c": np.array([0.0, 1.0, 10.0])}})
    v_end = result.series["damper/velocity"][-1]
    assert v_end[0] < v_end[1] < v_end[2] < 0.0  # more drag, slower fall


def test_unpublished_input_is_refused_by_name():
    with pytest.raises(ParameterError, match=r"node 'plant' \(Fall\) reads damper/force, which no node publishes"):
        engine.simulate(Graph({"plant": Node(Fall, {}, "pacer")}, h=1e-3, steps=10))


def test_graph_checks_its_shape():
    with pytest.raises(ValueError, match="exactly one"):
        Graph({"drag": Node(Drag)}, h=1e-3, steps=10)
    with pytest.raises(ValueError, match="role"):
        Node(Drag, role="plant")
