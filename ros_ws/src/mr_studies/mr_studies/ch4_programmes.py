"""The Ch. 4 test programme of the prototype MR strut, as runs of the Ch. 4 scenario family (thesis Secs. 4.4, 4.5).

Each :class:`Programme` is a scenario of the family (``ch4_*``) with the test machine's settings of one test, the
exchange step it needs and its duration:

* quasi-steady: velocity steps at 0.01-0.4 m/s in compression at 0, 0.5, 1 and 2 A (Sec. 4.4, Figs. 4-6, 4-7); each
  covers the stroke it needs for a settled second half (a quarter second of constant velocity, 2 mm at least, the
  40 mm of the ``ch4_velocity_step`` scenario at most); the pressure drop is ``P_2 - P_1`` averaged over the second
  half of the constant-velocity phase (:func:`quasi_steady_drop`);
* bulk modulus: the 0 -> 0.1 m/s step at 0.5 and 1 A, 50 us step for the transient (Fig. 4-10);
* gas: the stationary 2 mm increments, isothermal (m = 1, Fig. 4-11(a)); the full sines 25 mm and 10 mm at 0.5 Hz
  (Figs. 4-11(b), 4-13, 4-14) and the 25 mm / 3 Hz half sine (Fig. 4-15);
* time constant: current steps 0.5 -> 1 A and 0.5 -> 2 A at a constant 0.1 m/s (Fig. 4-16, Eq. 4-2).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from mr_bringup.scenario import Scenario, load_scenario

QS_VELOCITIES = (0.01, 0.02, 0.05, 0.1, 0.2, 0.4)
QS_CURRENTS = (0.0, 0.5, 1.0, 2.0)
#: Constant-velocity time of a quasi-steady step (s), and its stroke bounds (m).
QS_HOLD_S, QS_TRAVEL = 0.25, (2e-3, 40e-3)
T_START = 0.02            # rest before the motion (the field settles, 11 lags of 1.8 ms)
CURRENT_STEP_VELOCITY = 0.1
CURRENT_STEPS = ((0.5, 1.0), (0.5, 2.0))


@dataclass(frozen=True)
class Programme:
    """One test: a scenario of the family with the machine's settings, its step and duration."""

    name: str
    scenario: str
    kind: str                      # "quasi_steady", "velocity_step", "stationary", "sine", "half_sine", "current_step"
    machine: dict = field(default_factory=dict)
    h: float = 1e-4
    duration: float = 0.5
    isothermal: bool = False

    def load(self, strut: dict | None = None, valve_field: dict | None = None) -> Scenario:
        """The scenario of this test, with the strut and valve-field parameters ``strut`` / ``valve_field``."""
        sc = load_scenario(self.scenario, mode="lockstep").with_params("test_machine", **self.machine)
        if strut:
            sc = sc.with_params("strut", **strut)
        if valve_field:
            sc = sc.with_params("valve_field", **valve_field)
        return _with_timing(sc, self.h, self.duration)

    def constant_velocity(self) -> tuple[float, float]:
        """Start and end (s) of the constant-velocity phase of a velocity step."""
        m = self.machine
        v, a = m["velocity"], 20.0
        start = T_START + v / a
        return start, start + m["travel"] / v - v / a


def _with_timing(sc: Scenario, h: float, duration: float) -> Scenario:
    return replace(sc, h=h, duration=duration)


def _velocity_step(name, velocity, current, h, travel=None, **extra) -> Programme:
    travel = float(np.clip(velocity * QS_HOLD_S, *QS_TRAVEL)) if travel is None else travel
    machine = dict(programme="velocity_step", velocity=velocity, travel=travel, current=current, t_start=T_START,
                   **extra)
    span = T_START + travel / velocity + velocity / 20.0 + 0.01
    return Programme(name, "ch4_velocity_step", "quasi_steady", machine, h, round(span, 4))


def quick_programmes() -> list[Programme]:
    """A short programme that still informs all six parameters (the tests' and ``--quick``'s): quasi-steady steps
    at 0.05 and 0.2 m/s at 0 and 1 A, the 1 A velocity step, five stationary increments, the half sine and the
    0.5 -> 2 A current step."""
    full = {p.name: p for p in programmes()}
    keep = [full[f"qs_{v:g}ms_{i:g}A"] for i in (0.0, 1.0) for v in (0.05, 0.2)]
    keep += [full["velocity_step_1A"], full["half_sine_25mm_3Hz"]]
    stationary = full["stationary"]
    keep.append(replace(stationary, machine={**stationary.machine, "travel": 0.01, "dwell": 0.1}, duration=1.1))
    keep.append(replace(full["current_step_0.5_2A"], duration=0.2))
    return keep


def programmes() -> list[Programme]:
    """The whole Ch. 4 test programme (see the module docstring)."""
    runs = [_velocity_step(f"qs_{v:g}ms_{i:g}A", v, i, 2e-4) for i in QS_CURRENTS for v in QS_VELOCITIES]
    for i in (0.5, 1.0):
        runs.append(Programme(f"velocity_step_{i:g}A", "ch4_velocity_step", "velocity_step",
                              dict(programme="velocity_step", velocity=0.1, travel=0.01, current=i,
                                   t_start=T_START), 5e-5, 0.12))
    runs.append(Programme("stationary", "ch4_stationary", "stationary",
                          dict(programme="stationary", velocity=0.02, travel=0.04, increment=0.002, dwell=0.2,
                               t_start=T_START), 1e-3, 6.2, isothermal=True))
    runs.append(Programme("sine_25mm_0.5Hz", "ch4_sine_25mm", "sine",
                          dict(programme="sine", amplitude=0.025, frequency=0.5, current=0.25, t_start=T_START),
                          2e-4, 2.04))
    runs.append(Programme("sine_10mm_0.5Hz", "ch4_sine_10mm", "sine",
                          dict(programme="sine", amplitude=0.01, frequency=0.5, current=0.5, t_start=T_START),
                          2e-4, 2.04))
    runs.append(Programme("half_sine_25mm_3Hz", "ch4_half_sine", "half_sine",
                          dict(programme="half_sine", amplitude=0.025, frequency=3.0, current=1.0, t_start=T_START),
                          1e-4, 0.2))
    for i1, i2 in CURRENT_STEPS:
        runs.append(Programme(f"current_step_{i1:g}_{i2:g}A", "ch4_current_step", "current_step",
                              dict(programme="velocity_step", velocity=CURRENT_STEP_VELOCITY, travel=0.025,
                                   current=i1, current_2=i2, t_switch=0.15, t_start=T_START), 5e-5, 0.25))
    return runs


def quasi_steady_drop(prog: Programme, t: np.ndarray, fluid: np.ndarray, gas: np.ndarray) -> float:
    """Sec. 4.4: the mean of ``P_2 - P_1`` (Pa) over the second half of the constant-velocity phase."""
    start, end = prog.constant_velocity()
    half = (t >= 0.5 * (start + end)) & (t <= end)
    return float(np.mean(fluid[half] - gas[half]))

