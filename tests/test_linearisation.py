"""Feedback linearisation makes the damper follow F_d = D v (Fig. 5-6 analogue); `mrs tune-fl` improves its gains.

Under 0-25 Hz broadband displacement (scenario fl_rig, the Sec. 5.4 rig) the force/velocity
slope of the linearised damper is within 10 % of the set-point gain D for D = 2-10 kNs/m, and
for D = 20 kNs/m the force saturates below D v at high velocity.
"""

import numpy as np
import pytest

from mr_bringup.scenario import load_scenario
from mr_sim.engine import simulate
from mr_studies.tune_fl import THESIS_B, THESIS_G, tune

D_VALUES = np.array([2e3, 4e3, 6e3, 8e3, 10e3, 20e3])


@pytest.fixture(scope="module")
def rig():
    sc = load_scenario("fl_rig")
    s = simulate(sc, batch={"controller": {"D": D_VALUES}}, keep=["damper/force", "damper/velocity"]).series
    start = int(round(sc.skip_s / sc.h))
    return s["damper/velocity"][start:, 0], s["damper/force"][start:]


def test_slope_within_10_percent(rig):
    v, forces = rig
    print(f"excitation: RMS velocity {v.std():.3f} m/s, peak {np.abs(v).max():.3f} m/s")
    for i, d in enumerate(D_VALUES[:-1]):
        slope = forces[:, i] @ v / (v @ v)
        print(f"D = {d / 1e3:4.0f} kNs/m: force/velocity slope {slope / 1e3:6.2f} kNs/m ({slope / d - 1:+.1%})")
        assert abs(slope / d - 1) < 0.10


def test_saturates_at_20_knsm(rig):
    v, forces = rig
    f = forces[:, -1]
    fast = np.abs(v) > 0.08
    ratio = np.mean(np.abs(f[fast])) / np.mean(D_VALUES[-1] * np.abs(v[fast]))
    slow = np.abs(v) < 0.03
    ratio_slow = np.mean(np.abs(f[slow])) / np.mean(D_VALUES[-1] * np.abs(v[slow]))
    print(f"D = 20 kNs/m: |F| / (D |v|) = {ratio:.2f} beyond 0.08 m/s, {ratio_slow:.2f} below 0.03 m/s; "
          f"peak force {np.abs(f).max():.0f} N")
    assert ratio < 0.85
    assert ratio < ratio_slow - 0.1


def test_tune_fl_improves_on_thesis_gains():
    result = tune(duration=10.0, show_progress=False)
    print(result)
    assert result["error_pct"] < 0.5 * result["thesis_gains"]["error_pct"]
    assert result["thesis_gains"]["G"] == THESIS_G and result["thesis_gains"]["B"] == THESIS_B
    assert 1e-4 < result["G"] < 3e-3
    assert [p["D"] for p in result["per_gain"]] == [2000.0, 4000.0, 6000.0, 8000.0, 10000.0]
