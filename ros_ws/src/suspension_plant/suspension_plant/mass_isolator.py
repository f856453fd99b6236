"""The SDOF mass-isolator of thesis Sec. 5.5.1 (Fig. 5-7) and its Ch. 6 variant (Sec. 6.3).

A mass M on a spring K_iso and the damper, both to a moving base x_b (the road topics)::

    M x_m'' = -K_iso (x_m - x_b) - F

Defaults M = 115 kg, K_iso = 113.5 kN/m (5 Hz; damping ratio 0.1 with the MR damper off);
``mass_isolator_ch6``: M = 80 kg, K_iso = 78.5 kN/m.  Outputs as the quarter car, with the base
velocity on ``plant/wheel_velocity`` and no tyre force.
"""

from __future__ import annotations

import numpy as np

from mr_core.block import ParamSpec, column
from suspension_plant.linear_plant import LinearPlant, augmented

SDOF_OUTPUTS = ("plant/body_velocity", "plant/wheel_velocity", "damper/displacement", "damper/velocity",
                "plant/body_acceleration", "plant/suspension_travel")


class MassIsolator(LinearPlant):
    """SDOF mass-isolator on a moving base (Sec. 5.5.1 defaults)."""

    NAME = "mass_isolator"
    STATES = ("x_m", "v_m")
    OUTPUTS = SDOF_OUTPUTS
    #: Everything relative to the base is that of the base at t_k (DESIGN 4): the damper sees the base
    #: velocity of the same instant, the acceleration the damper force too.
    FEEDTHROUGH = ("plant/wheel_velocity", "damper/displacement", "damper/velocity", "plant/body_acceleration",
                   "plant/suspension_travel")
    DEPENDS = {**{t: ("road/displacement", "road/velocity") for t in FEEDTHROUGH},
               "plant/body_acceleration": ("road/displacement", "damper/force")}
    PARAMS = (
        ParamSpec("M", 115.0, "isolated mass (Sec. 5.5.1)", unit="kg", lo=1e-3, hi=1e5),
        ParamSpec("K_iso", 113500.0, "isolator spring stiffness (Sec. 5.5.1)", unit="N/m", lo=1.0, hi=1e9),
    )

    def _matrices(self, p, n):
        M, K = column(p["M"], n), column(p["K_iso"], n)
        z, one = np.zeros(n), np.ones(n)
        A = np.stack([np.stack([z, one], -1), np.stack([-K / M, z], -1)], 1)
        aug = augmented(A, np.stack([z, K / M], -1), np.stack([z, z], -1), np.stack([z, -1 / M], -1))
        #                 x_m     v_m   x_b   v_b   F
        C = np.stack([
            np.stack([z, one, z, z, z], -1),            # mass velocity
            np.stack([z, z, z, one, z], -1),            # base velocity
            np.stack([one, z, -one, z, z], -1),         # damper extension
            np.stack([z, one, z, -one, z], -1),         # extension rate
            np.stack([-K / M, z, K / M, z, -1 / M], -1),  # mass acceleration
            np.stack([one, z, -one, z, z], -1),         # working space
        ], 1)
        return aug, C


class MassIsolatorCh6(MassIsolator):
    """The Ch. 6 HILS isolator (Sec. 6.3): M = 80 kg, K_iso = 78.5 kN/m."""

    NAME = "mass_isolator_ch6"
    PARAMS = (
        ParamSpec("M", 80.0, "isolated mass (Sec. 6.3)", unit="kg", lo=1e-3, hi=1e5),
        ParamSpec("K_iso", 78500.0, "isolator spring stiffness (Sec. 6.3)", unit="N/m", lo=1.0, hi=1e9),
    )
