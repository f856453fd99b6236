"""The Carrera Magneshock of the Sec. 6.4 quarter-car HILS study, as a parameter set of the dynamic model.

The thesis tests a Carrera Magneshock [150], "made specifically for primary vehicle applications", and
develops no model of it (Sec. 6.1); it scales the measured force by 0.36 to give the quarter car a
zero-field damping ratio of about 0.2 (Sec. 6.4), and tunes the force generator to G = 0.001 A/N,
B = 0.8 (Sec. 6.4.1, Fig. 6-12).  This block is :class:`~mr_damper_model.dynamic_damper.MRDamper`
(thesis Sec. 5.2, Fig. 5-1(b)) with a parameter set chosen against those statements, with
``force_scale`` = 0.36 (the scenarios set it; the block's default stays 1, the real damper).  The
targets and what the set achieves are in docs/damper_model.md and ``test/test_carrera_damper.py``:

* Zero field.  The Fig. 6-12 floor is "governed by the viscosity of the MR fluid", with a yield
  effect "due to seal friction": ``C_post`` = 1100 Ns/m with ``F_y0`` = 130 N.  Scaled, a 0 A sine at
  1.6 Hz (the sprung-mass mode) and 10 mm dissipates the energy of an equivalent viscous damper
  ``C_eq = 0.36 E / (pi omega A^2)`` = 0.99 kNs/m, a damping ratio ``C_eq / (2 sqrt(K M_c))`` = 0.198 on
  the Sec. 6.4 car (250 kg, 25 kN/m).  The friction makes ``C_eq`` fall with amplitude, so the ratio is
  stated at that amplitude: 0.32 at 5 mm, 0.13 at 25 mm.
* Field.  ``F_ysat`` = 2000 N with ``I_sat`` = 0.72 A: the scaled slope at small currents,
  0.36 F_ysat / I_sat = 1000 N/A, is the inverse of the thesis' feed-forward gain G = 0.001 A/N, so
  G |F_d| alone nearly tracks the demand and B = 0.8 corrects the rest (``mrs tune-fl --damper carrera``
  finds G = 0.00094 A/N).  The yield force saturates towards 0.36 (F_y0 + F_ysat) = 767 N (scaled).
  On the Fig. 6-12 sine (5 mm, 4 Hz), with the thesis' gains: D = 6 kNs/m gives a fitted damping rate of
  5.7 kNs/m, correlation 0.996; D = 10 kNs/m is tracked below 0.06 m/s (10.2 kNs/m) and falls to 65 % of
  the demand near the peak velocity, the field saturated; at D = 2 kNs/m the force stays above the demand
  99 % of the cycle.  What is not met: the thesis' "the current is set to 0 A" at D = 2 kNs/m (ours is
  zero 7 % of the cycle).  It cannot hold together with the damping ratio of 0.2: a floor above 2 kNs/m
  times v over the 4 Hz cycle dissipates at least what a 2 kNs/m damper does there, twice the 1 kNs/m
  of zeta = 0.2, and with B = 0.8 the force generator keeps the current at zero only while the floor is
  above (1 + B) / B = 2.25 times the demand.
* Dynamics as the Ch. 5 set (k = 10 MN/m, m_f = 3 kg, C_pre = 50 kNs/m, tau = 3 ms): the thesis
  identifies none of them for this damper.
"""

from __future__ import annotations

import dataclasses

from mr_damper_model.dynamic_damper import MRDamper

#: The Carrera set: MRDamper parameters that differ from the Ch. 5 (RD-1005-3) defaults (module docstring).
CARRERA = {"C_post": 1100.0, "F_y0": 130.0, "F_ysat": 2000.0, "I_sat": 0.72}
#: The thesis' force scaling of the measured Carrera force (Sec. 6.4), set by the Sec. 6.4 scenarios.
THESIS_FORCE_SCALE = 0.36


class CarreraDamper(MRDamper):
    """The Carrera Magneshock of Sec. 6.4: :class:`MRDamper` with the :data:`CARRERA` defaults."""

    NAME = "mr_carrera"
    PARAMS = tuple(dataclasses.replace(s, default=CARRERA[s.name],
                                       description=f"{s.description}; Carrera set (carrera_damper.py)")
                   if s.name in CARRERA else s for s in MRDamper.PARAMS)
