"""The passive SDOF transmissibility from a simulation matches the closed form.

|(c s + k) / (M s^2 + c s + k)| within 5 % over 1-20 Hz.  The exchange step is 0.2 ms here: the
damper force reaches the plant one exchange later (DESIGN 4), a phase lag of about 1.5 h that at
the default h = 1 ms would alone shift |T| at 20 Hz by some 7 %.
"""

import numpy as np

from mr_analysis.transfer import analytic_sdof_transmissibility, transmissibility
from mr_bringup.scenario import load_scenario
from mr_sim.engine import simulate


def test_passive_sdof_transmissibility():
    sc = load_scenario("sdof_passive", duration=40.0).with_params("road", shape="white100")
    sc.h = 2e-4
    sc = sc.with_params("road", dt=sc.h)
    s = simulate(sc, keep=["plant/body_velocity", "plant/wheel_velocity"]).series
    start = int(round(sc.skip_s / sc.h))
    f, t_sim = transmissibility(s["plant/wheel_velocity"][start:], s["plant/body_velocity"][start:], sc.h)
    plant, damper = sc.nodes["plant"].params, sc.nodes["damper"].params
    t_ref = analytic_sdof_transmissibility(f, plant.get("M", 115.0), plant.get("K_iso", 113500.0), damper["C_p"])
    band = (f >= 1.0) & (f <= 20.0)
    err = np.abs(t_sim[band] / t_ref[band] - 1.0)
    print(f"worst error {err.max():.2%} at {f[band][np.argmax(err)]:.2f} Hz, mean {err.mean():.2%}")
    assert err.max() < 0.05
