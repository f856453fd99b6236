"""The exchange schedule derived from the blocks' declarations (mr_sim.dataflow, DESIGN 4), on toy blocks.

A plant whose relative kinematics feed through from a source and whose acceleration feeds through from the
damper force; a direct-feedthrough damper; a controller that is sampled or direct-feedthrough.  Checked: the
order within a step (the plant evaluated twice around the damper), a token only where a loop of feedthrough
edges needs one (and on the reader's feedback input), an algebraic loop without a feedback input refused
naming it, and the engine firing exactly that schedule (Gauss-Seidel: the force of x_k acts over [t_k, t_k+1]).
"""

import numpy as np
import pytest

from mr_core.block import Block, ParamSpec
from mr_sim import engine
from mr_sim.dataflow import ScheduleError, derive, schedule_of
from mr_sim.graph import Graph, Node


class Source(Block):
    """u_k = k (a ramp), sampled: the next sample from each step."""

    NAME = "source"
    OUTPUTS = ("road/velocity",)

    def _reset(self, params, n):
        self.k = 0
        return {"road/velocity": np.zeros(n)}

    def step(self, inputs, h):
        self.k += 1
        return {"road/velocity": np.full(self.n, float(self.k))}


class Plant(Block):
    """x' = -F (x the state); relative velocity x - u feeds through from the source, acceleration from F."""

    NAME = "plant"
    INPUTS = ("road/velocity", "damper/force")
    OUTPUTS = ("plant/body_velocity", "damper/velocity", "plant/body_acceleration")
    FEEDTHROUGH = ("damper/velocity", "plant/body_acceleration")
    DEPENDS = {"damper/velocity": ("road/velocity",), "plant/body_acceleration": ("damper/force",)}

    def _reset(self, params, n):
        self.x = np.ones(n)
        return {"plant/body_velocity": self.x.copy(), "damper/velocity": self.x.copy(),
                "plant/body_acceleration": np.zeros(n)}

    def output(self, inputs, h):
        return {"damper/velocity": self.x - inputs["road/velocity"], "plant/body_acceleration": -inputs["damper/force"]}

    def step(self, inputs, h):
        self.x = self.x - h * inputs["damper/force"]
        return {"plant/body_velocity": self.x.copy()}


class Damper(Block):
    """F = c v + g I, direct-feedthrough on both inputs."""

    NAME = "damper"
    INPUTS = ("damper/velocity", "damper/current_cmd")
    OUTPUTS = ("damper/force",)
    FEEDTHROUGH = OUTPUTS
    PARAMS = (ParamSpec("c", 2.0, "damping", "N s/m", 0.0, 10.0),)

    def _reset(self, params, n):
        return {"damper/force": np.zeros(n)}

    def output(self, inputs, h):
        return {"damper/force": self.params["c"] * inputs["damper/velocity"] + 0.5 * inputs["damper/current_cmd"]}

    def step(self, inputs, h):
        return {}


class Controller(Block):
    """I = 0.1 (v - F); sampled (one step of computation delay) or, with delay 0, direct-feedthrough; the force is
    a feedback input (a token may sit on it)."""

    NAME = "controller"
    INPUTS = ("damper/velocity", "damper/force")
    OUTPUTS = ("damper/current_cmd",)
    FEEDBACK = ("damper/force",)
    PARAMS = (ParamSpec("delay", 1, "computation delay", "", 0, 1, kind="int", batchable=False),)

    @classmethod
    def feedthrough_outputs(cls, params):
        return cls.OUTPUTS if params["delay"] == 0 else ()

    def _reset(self, params, n):
        return {"damper/current_cmd": np.zeros(n)}

    def _law(self, inputs):
        return {"damper/current_cmd": 0.1 * (inputs["damper/velocity"] - inputs["damper/force"])}

    def output(self, inputs, h):
        return self._law(inputs)

    def step(self, inputs, h):
        return {} if self.feedthrough else self._law(inputs)


class StubbornController(Controller):
    """The same law, but the force may not be read late: no place for a token."""

    FEEDBACK = ()


def graph(delay=1, controller=Controller, steps=5):
    return Graph({"road": Node(Source, {}, "source"), "plant": Node(Plant, {}, "pacer"), "damper": Node(Damper),
                  "controller": Node(controller, {"delay": delay})}, h=0.1, steps=steps)


def test_sampled_controller_plant_evaluated_around_the_damper_no_token():
    schedule = schedule_of(graph(delay=1))
    assert schedule.order == (("plant", ("damper/velocity",)), ("damper", ("damper/force",)),
                              ("plant", ("plant/body_acceleration",)))
    assert schedule.tokens == ()
    assert "plant(damper/velocity) -> damper(damper/force) -> plant(plant/body_acceleration)" in schedule.describe()


def test_feedthrough_controller_gets_a_token_on_its_force_feedback():
    schedule = schedule_of(graph(delay=0))
    (token,) = schedule.tokens
    assert (token.publisher, token.topic, token.reader) == ("damper", "damper/force", "controller")
    assert schedule.delayed_inputs("controller") == ("damper/force",)
    assert [n for n, _ in schedule.order] == ["plant", "controller", "damper", "plant"]
    text = schedule.describe()
    assert "token on damper/force (damper -> controller)" in text
    assert "controller -[damper/current_cmd]" not in text and "[damper/current_cmd] damper" in text  # the loop named
    assert schedule.tokens_of("controller", {"damper/force": 0.0}) == ["damper/force=0.0"]


def test_algebraic_loop_without_a_feedback_input_is_refused_naming_it():
    with pytest.raises(ScheduleError, match=r"algebraic loop damper -> \[damper/force\] controller -> "
                                            r"\[damper/current_cmd\] damper"):
        schedule_of(graph(delay=0, controller=StubbornController))
    with pytest.raises(ScheduleError, match="compute_delay_steps"):  # and says what to do about it
        engine.simulate(graph(delay=0, controller=StubbornController))


def test_self_loop_refused():
    with pytest.raises(ScheduleError, match=r"algebraic loop a -> \[x\] a"):
        derive({"a": (("x",), ("x",), {"x": ("x",)}, ())})


@pytest.mark.parametrize("delay", [0, 1])
def test_engine_fires_the_schedule_gauss_seidel(delay):
    """By hand: F_k = c (x_k - u_k) + I/2 acts over [t_k, t_k+1]; I from step k-1 (delay 1) or from v_k and the
    force of step k-1 (delay 0, the token)."""
    result = engine.simulate(graph(delay=delay, steps=6), backend="numpy")
    s = result.series
    x, u, current, f_prev = 1.0, 0.0, 0.0, 0.0
    for k in range(7):
        v = x - u
        if delay == 0:
            current = 0.1 * (v - f_prev)
        force = 2.0 * v + 0.5 * current
        assert s["damper/velocity"][k] == pytest.approx(v, abs=1e-12)
        assert s["damper/current_cmd"][k] == pytest.approx(current, abs=1e-12)
        assert s["damper/force"][k] == pytest.approx(force, abs=1e-12)
        assert s["plant/body_acceleration"][k] == pytest.approx(-force, abs=1e-12)
        assert s["plant/body_velocity"][k] == pytest.approx(x, abs=1e-12)
        if delay == 1:
            current = 0.1 * (v - force)  # the law of step k, applied at step k + 1
        x, u, f_prev = x - 0.1 * force, u + 1.0, force
