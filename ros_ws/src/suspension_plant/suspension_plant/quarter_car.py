"""The quarter-car plant of thesis Sec. 5.6.1, Fig. 5-11, Table 5-2.

States (from static equilibrium, heave up positive): body x_c, v_c and wheel x_w, v_w::

    M_c x_c'' = -K (x_c - x_w) - F
    M_w x_w'' =  K (x_c - x_w) + F - K_w (x_w - z_r) - C_w (x_w' - z_r')

F is the damper force (> 0 resists extension x_c - x_w).  The suspension has no damping of its
own: all of it comes from the damper node (ideal viscous C_p for the passive benchmark).

Outputs: body/wheel velocities, damper extension and rate, body acceleration (direct-feedthrough:
at t_k with the damper force of t_k), suspension working space x_c - x_w and the dynamic tyre
contact force K_w (z_r - x_w) + C_w (z_r' - x_w') (compression positive).
"""

from __future__ import annotations

import numpy as np

from mr_core.block import ParamSpec, column
from suspension_plant.linear_plant import LinearPlant, augmented

MASS = dict(unit="kg", lo=1e-3, hi=1e5)
STIFF = dict(unit="N/m", lo=1.0, hi=1e9)


class QuarterCar(LinearPlant):
    """Two-degree-of-freedom quarter car (Table 5-2 defaults)."""

    NAME = "quarter_car"
    STATES = ("x_c", "v_c", "x_w", "v_w")
    #: At t_k (DESIGN 4): the body acceleration with the damper force of t_k, the tyre force with the road of t_k.
    FEEDTHROUGH = ("plant/body_acceleration", "plant/tyre_force")
    DEPENDS = {"plant/body_acceleration": ("damper/force",), "plant/tyre_force": ("road/displacement", "road/velocity")}
    OUTPUTS = (
        "plant/body_velocity",
        "plant/wheel_velocity",
        "damper/displacement",
        "damper/velocity",
        "plant/body_acceleration",
        "plant/suspension_travel",
        "plant/tyre_force",
    )
    PARAMS = (
        ParamSpec("M_c", 300.0, "mass of the car body (Table 5-2)", **MASS),
        ParamSpec("M_w", 35.0, "mass of the wheel assembly (Table 5-2)", **MASS),
        ParamSpec("K", 20000.0, "suspension stiffness (Table 5-2)", **STIFF),
        ParamSpec("K_w", 200000.0, "tyre stiffness (Table 5-2)", **STIFF),
        ParamSpec("C_w", 80.0, "tyre damping rate (Table 5-2)", unit="Ns/m", lo=0.0, hi=1e6),
    )

    def _matrices(self, p, n):
        Mc, Mw, K, Kw, Cw = (column(p[k], n) for k in ("M_c", "M_w", "K", "K_w", "C_w"))
        z = np.zeros(n)
        one = np.ones(n)
        A = np.stack([
            np.stack([z, one, z, z], -1),
            np.stack([-K / Mc, z, K / Mc, z], -1),
            np.stack([z, z, z, one], -1),
            np.stack([K / Mw, z, -(K + Kw) / Mw, -Cw / Mw], -1),
        ], 1)
        M = augmented(A, np.stack([z, z, z, Kw / Mw], -1), np.stack([z, z, z, Cw / Mw], -1),
                      np.stack([z, -1 / Mc, z, 1 / Mw], -1))
        #          x_c      v_c  x_w      v_w   z_r  v_r  F
        C = np.stack([
            np.stack([z, one, z, z, z, z, z], -1),              # body velocity
            np.stack([z, z, z, one, z, z, z], -1),              # wheel velocity
            np.stack([one, z, -one, z, z, z, z], -1),           # damper extension
            np.stack([z, one, z, -one, z, z, z], -1),           # extension rate
            np.stack([-K / Mc, z, K / Mc, z, z, z, -1 / Mc], -1),  # body acceleration
            np.stack([one, z, -one, z, z, z, z], -1),           # working space
            np.stack([z, z, -Kw, -Cw, Kw, Cw, z], -1),          # dynamic tyre force
        ], 1)
        return M, C
