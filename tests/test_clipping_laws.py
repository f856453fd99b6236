"""Semi-active strategies never put energy in; the fully active one does when asked.

Every control path has the controller's one step of computation delay (DESIGN 4; the damper and
the ideal actuator answer at once): the force the plant feels at step k was commanded from the
measurements of step k - 1.  So the
statements are checked where they are exact: the command of step k + 1 against the velocity it
was computed from (a semi-active law never asks for energy input), and the MR damper's force
against the damper's own motion at every step (a passive device: it never returns more energy
than its compressibility spring has stored).  The same-index product F_k v_rel,k is reported.
"""

import numpy as np
import pytest

from mr_bringup.scenario import load_scenario
from mr_damper_model.dynamic_damper import MRDamper
from mr_sim.engine import simulate

SEMI_ACTIVE = {
    "sdof_ideal_semiactive_skyhook": {},
    "quarter_car_ideal_semiactive_modified_skyhook": {},
    "sdof_linearised_skyhook": {},
    "quarter_car_linearised_modified_skyhook": {},
    "quarter_car_onoff": {},
}


def run(name, duration=10.0, **controller):
    sc = load_scenario(name, duration=duration)
    if controller:
        sc = sc.with_params("controller", **controller)
    return sc, simulate(sc).series


@pytest.mark.parametrize("name", SEMI_ACTIVE)
def test_semi_active_never_demands_energy_input(name):
    sc, s = run(name)
    v_rel, f_d, current = s["damper/velocity"], s["damper/force_demand"], s["damper/current_cmd"]
    # the law's command of step k+1 against the measurement of step k it was computed from
    strategy = sc.nodes["controller"].params["strategy"]
    if strategy.startswith("ideal_semiactive"):
        assert np.all(f_d[1:] * v_rel[:-1] >= 0.0)  # the ideal device's force is never an energy input
    elif strategy.startswith("linearised"):
        assert np.all(current[1:][f_d[1:] * v_rel[:-1] <= 0.0] == 0.0)  # off when F_d is not dissipative
        assert np.any(f_d[1:] * v_rel[:-1] < 0.0)  # (the skyhook demand does ask for it at times)
    f = s["damper/force"]
    same_step = f * v_rel
    dissipated = np.sum(same_step[same_step > 0]) * sc.h
    injected = -np.sum(same_step[same_step < 0]) * sc.h
    print(f"{name}: F v_rel < 0 at {np.mean(same_step < 0):.2%} of steps (latency), "
          f"energy {injected:.3g} J in vs {dissipated:.3g} J dissipated")
    assert injected < 0.05 * dissipated


@pytest.mark.parametrize("name", ["sdof_linearised_skyhook", "quarter_car_onoff",
                                  "quarter_car_linearised_modified_skyhook"])
def test_mr_damper_is_passive(name):
    sc, s = run(name)
    k_spring = next(s.default for s in MRDamper.PARAMS if s.name == "k")  # compressibility stiffness
    f, x = s["damper/force"], s["damper/displacement"]
    work = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(x))])  # energy absorbed, J
    stored = f ** 2 / (2 * k_spring)
    print(f"{name}: absorbed {work[-1]:.3g} J, worst margin {np.min(work + stored):.3g} J")
    assert np.all(work + stored >= -1e-3 * max(work[-1], 1.0))
    assert work[-1] > 0


def test_fully_active_puts_energy_in_when_asked():
    sc, s = run("sdof_fully_active_skyhook")
    v_rel, f_d, f = s["damper/velocity"], s["damper/force_demand"], s["damper/force"]
    asked = f_d[1:] * v_rel[:-1] < 0
    print(f"fully active: energy input demanded at {asked.mean():.1%} of steps")
    assert asked.mean() > 0.05
    np.testing.assert_array_equal(f, f_d)  # the ideal actuator delivers it at once (direct-feedthrough)
    assert np.sum(np.minimum(f * v_rel, 0.0)) * sc.h < -1.0  # and energy flows into the system
