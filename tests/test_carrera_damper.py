"""The Carrera Magneshock set of Sec. 6.4 against the thesis' statements about it (docs/damper_model.md).

* zero field, force scaled by 0.36: damping ratio about 0.2 on the Sec. 6.4 quarter car's sprung mass
  (equivalent viscous damping of the energy dissipated per cycle at 1.6 Hz, 10 mm);
* Fig. 6-12 (5 mm, 4 Hz sine, force generator G = 0.001 A/N, B = 0.8, on the scaled force): linear at
  D = 6 kNs/m, tracked up to about 0.06 m/s and saturated beyond at D = 10 kNs/m, above the demand at
  D = 2 kNs/m (the set-point below the device's floor).
"""

import math

import numpy as np
import pytest

from mr_bringup.scenario import load_scenario
from mr_damper_model.carrera_damper import THESIS_FORCE_SCALE, CarreraDamper
from mr_damper_model.sine_response import sine_response
from mr_sim.engine import simulate
from mr_studies.tune_fl import tune
from suspension_plant.quarter_car import QuarterCarCh6

AMP_MM, FREQ_HZ = 10.0, 1.6  # the stated amplitude and the sprung-mass frequency of the damping-ratio test


def damping_ratio(amp_mm=AMP_MM, freq_hz=FREQ_HZ, current=0.0) -> float:
    """zeta = C_eq / (2 sqrt(K M_c)), C_eq = 0.36 E / (pi omega A^2) from the energy E of a sine cycle."""
    params = {s.name: s.default for s in CarreraDamper.PARAMS}
    r = sine_response(current, freq_hz, amp_mm, params, cycles=3, h=1e-3)
    energy = np.trapezoid(r["F"], r["x"])  # dissipated per cycle (F > 0 resists extension)
    c_eq = THESIS_FORCE_SCALE * energy / (math.pi * 2.0 * math.pi * freq_hz * (amp_mm * 1e-3) ** 2)
    car = {s.name: s.default for s in QuarterCarCh6.PARAMS}
    return c_eq / (2.0 * math.sqrt(car["K"] * car["M_c"]))


def test_zero_field_damping_ratio_is_about_0_2():
    zeta = damping_ratio()
    print(f"zeta at {AMP_MM:g} mm, {FREQ_HZ:g} Hz: {zeta:.3f}; 5 mm {damping_ratio(5.0):.3f}, "
          f"25 mm {damping_ratio(25.0):.3f}")
    assert 0.18 < zeta < 0.22
    # seal friction: the equivalent damping falls with amplitude
    assert damping_ratio(5.0) > zeta > damping_ratio(25.0)


@pytest.fixture(scope="module")
def fig_6_12():
    """The Fig. 6-12 runs at D = 2, 6 and 10 kNs/m: the last full second (4 cycles) of each."""
    sc = load_scenario("fl_rig_carrera")
    d = np.array([2000.0, 6000.0, 10000.0])
    res = simulate(sc, batch={"controller": {"D": d}}, keep=["damper/force", "damper/velocity", "damper/current_cmd"])
    start = int(round(sc.skip_s / sc.h))
    series = {k: np.asarray(v).reshape(res.steps + 1, -1)[start:] for k, v in res.series.items()}
    i_max = {s.name: s.default for s in CarreraDamper.PARAMS}
    return {float(D): {"v": series["damper/velocity"][:, j], "F": series["damper/force"][:, j],
                       "I": series["damper/current_cmd"][:, j]} for j, D in enumerate(d)}, i_max


def rate(v, f):
    """Least-squares damping rate of F = c v (Ns/m)."""
    return float(np.dot(v, f) / np.dot(v, v))


def test_d6_follows_the_set_point(fig_6_12):
    run = fig_6_12[0][6000.0]
    c, corr = rate(run["v"], run["F"]), np.corrcoef(run["v"], run["F"])[0, 1]
    print(f"D = 6 kNs/m: rate {c:.0f} Ns/m, correlation {corr:.4f}")
    assert abs(c / 6000.0 - 1.0) < 0.10  # "the actual damping rate correlates very well with the desired value"
    assert corr > 0.99  # "highly linear"


def test_d10_saturates_beyond_0_06(fig_6_12):
    run = fig_6_12[0][10000.0]
    v, f = run["v"], run["F"]
    slow, fast = np.abs(v) < 0.06, np.abs(v) > 0.115
    c_slow = rate(v[slow], f[slow])
    short = np.mean(np.abs(f[fast])) / np.mean(10000.0 * np.abs(v[fast]))
    print(f"D = 10 kNs/m: rate below 0.06 m/s {c_slow:.0f} Ns/m; force / demand near the peak velocity {short:.2f}; "
          f"peak current {run['I'].max():.2f} A")
    assert abs(c_slow / 10000.0 - 1.0) < 0.15  # achieved up to about 0.06 m/s
    assert short < 0.7  # falls short beyond: the field saturates
    # the yield force is saturated where it falls short (tanh(I / I_sat) > 0.9)
    assert np.tanh(run["I"][fast].mean() / fig_6_12[1]["I_sat"]) > 0.9


def test_d2_set_point_below_the_floor(fig_6_12):
    run = fig_6_12[0][2000.0]
    above = np.mean(np.abs(run["F"]) >= 2000.0 * np.abs(run["v"]))
    zero = np.mean(run["I"] < 1e-9)
    print(f"D = 2 kNs/m: force above the demand {above:.0%} of the cycle, current zero {zero:.0%}")
    assert above > 0.9  # the desired force is not achieved: the floor governs


def test_tune_fl_carrera_reports_gains_beside_the_thesis():
    result = tune(damper="carrera", duration=1.5, show_progress=False)
    print(result)
    assert result["damper"] == "carrera" and result["scenario"] == "fl_rig_carrera"
    assert (result["thesis_gains"]["G"], result["thesis_gains"]["B"]) == (0.001, 0.8)
    assert result["error_pct"] <= result["thesis_gains"]["error_pct"]
    # our set needs a feed-forward gain near the thesis' (the set was chosen so: 0.36 F_ysat / I_sat ~ 1 / G)
    assert 0.5e-3 < result["G"] < 2e-3
