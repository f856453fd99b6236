"""Current to yield stress of a one-stage MR valve: Ch. 3 magnetics, Carlson's B-H curve, a first-order lag.

The test programmes of thesis Ch. 4 are set in coil current; the strut (:mod:`mr_damper_model.oleo_strut`) takes
a yield stress.  This element sits between them (topics ``landing/current_cmd`` A in, ``landing/yield_stress_cmd``
Pa out).

Static map.  The magnetic circuit of Sec. 3.5.2 read backwards: for the coil's ``N I`` ampere-turns, the fluid
flux density ``B_f`` solves Kirchhoff's law (Eq. 3-25) round the stage::

    N I = H_s(B_s) L_s + 2 H_f(B_f) h,   B_s = B_f A_f / A_1,   A_f = pi d t_b,   A_1 = pi t_a^2      (3-23..3-25)

with ``H_f`` from Carlson's B-H equation (Eq. 4-1, :meth:`MRFluid.field_strength
<mr_damper_model.fluids.MRFluid.field_strength>`, the curve Ch. 4 found right) and ``H_s`` from the 1018 steel
curve; ``L_s`` is the steel path of :func:`mr_damper_model.magnetic_circuit.steel_path_length`.  The yield
stress is the fluid's curve at ``B_f`` (:meth:`MRFluid.yield_stress`), scaled so that the calibration current
gives the identified yield stress::

    tau_s(I) = tau_y_1A  g(B_f(I)) / g(B_f(I_cal)),   g = AD57's tau_y(B) shape,  I_cal = 1 A           [Pa]

Sec. 4.4 identified 43 kPa at 1 A for the prototype (the Fraunhofer B-H data had predicted 16 kPa).  The
right-hand side rises as ``I^2`` at low current and levels off where ``B_f`` reaches 0.7 T, the fluid's
saturation point of Table 3-2 (about 1.2 A for the Table 4-1 valve).

Dynamics.  The yield stress follows the static map through the first-order lag of Eq. 4-2,
``G(s) = 1 / (tau s + 1)``: over a step of ``h`` with the current held (zero-order hold, exact)::

    tau_y(t + h) = tau_s + (tau_y(t) - tau_s) exp(-h / tau)

``tau`` = 1.8 ms for the prototype's current driver, magnetic circuit and fluid (Sec. 4.5.4); ``tau = 0`` is the
"ideal response" (the new yield stress at the end of the step).  The output is the state, so the element has no
direct feedthrough (its current reaches the strut one step later; at the Ch. 4 steps of 0.1 ms and less this
is a small fraction of the 1.8 ms lag).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping

import numpy as np

from mr_core import kernels
from mr_core.block import Block, ParameterError, ParamSpec, column
from mr_damper_model.fluids import AD57, steel_field_strength
from mr_damper_model.magnetic_circuit import steel_path_length

_VALVE = "thesis Table 4-1 (Ch. 4 prototype valve)"

#: Points of the static map's table (current from 0 to ``I_max``); linear interpolation between them is within
#: 1e-4 relative of the solved map (test_valve_field.py).
_TABLE_POINTS = 401


def fluid_flux_density(current, turns, gap, core_radius, flange_height, mean_diameter, steel_path) -> np.ndarray:
    """``B_f`` (T) for the coil current ``current`` (A): the root of Eq. 3-25 (bisection, monotone in ``B_f``).

    Geometry in m: ``gap`` h, ``core_radius`` t_a, ``flange_height`` t_b, ``mean_diameter`` d, ``steel_path`` L_s.
    """
    mmf = turns * np.abs(np.asarray(current, dtype=float))
    ratio = (np.pi * mean_diameter * flange_height) / (np.pi * core_radius ** 2)   # A_f / A_1

    def excess(b):
        return steel_field_strength(b * ratio) * steel_path + 2.0 * AD57.field_strength(b) * gap - mmf

    lo, hi = np.zeros_like(mmf), np.full_like(mmf, 2.5)    # 2.5 T: beyond any MR fluid's saturation
    for _ in range(60):                                     # 2.5 T / 2^60: far below rounding
        mid = 0.5 * (lo + hi)
        up = excess(mid) > 0.0
        lo, hi = np.where(up, lo, mid), np.where(up, mid, hi)
    return 0.5 * (lo + hi)


class ValveField(Block):
    """Coil current to MR fluid yield stress of a one-stage valve (Ch. 3 magnetics, Eq. 4-1, Eq. 4-2)."""

    NAME = "valve_field"
    INPUTS = ("landing/current_cmd",)
    OUTPUTS = ("landing/yield_stress_cmd",)
    FEEDTHROUGH = OUTPUTS
    DEPENDS = {"landing/yield_stress_cmd": ()}
    PARAMS = (
        ParamSpec("tau_y_1A", 43e3, "yield stress at the 1 A calibration current (43 kPa identified, Sec. 4.4; "
                  "16 kPa predicted from Fraunhofer's B-H data)", "Pa", 0.0, 2e5),
        ParamSpec("tau", 1.8e-3, "first-order lag of the yield stress, Eq. 4-2 (1.8 ms identified, Sec. 4.5.4; 0: "
                  "none)", "s", 0.0, 1.0),
        ParamSpec("I_max", 2.5, "current limit: commands are clipped to [0, I_max] (the 2.5 A wire rating, "
                  "Sec. 3.6.3)", "A", 0.1, 10.0),
        ParamSpec("turns", 136, f"coil turns N ({_VALVE})", "", 1, 100000, kind="int", batchable=False),
        ParamSpec("gap", 0.6e-3, f"annular gap h ({_VALVE})", "m", 1e-5, 0.01, batchable=False),
        ParamSpec("core_radius", 5.79e-3, f"bobbin core radius t_a ({_VALVE})", "m", 1e-4, 0.5, batchable=False),
        ParamSpec("flange_height", 2.89e-3, f"bobbin flange height t_b ({_VALVE})", "m", 1e-4, 0.5, batchable=False),
        ParamSpec("mean_diameter", 20.42e-3, f"mean gap diameter d ({_VALVE})", "m", 1e-3, 1.0, batchable=False),
        ParamSpec("length", 14e-3, f"stage length l ({_VALVE})", "m", 1e-3, 1.0, batchable=False),
        ParamSpec("outer_diameter", 28e-3, f"valve diameter D_p ({_VALVE})", "m", 1e-3, 1.0, batchable=False),
    )

    def _reset(self, params: dict, n: int) -> dict:
        self._currents, shape = _static_table(params)
        self._scale = column(params["tau_y_1A"], n) / np.interp(1.0, self._currents, shape)
        self._shape = shape
        self._tau = column(params["tau"], n)
        self._i_max = column(params["I_max"], n)
        self._y = np.zeros(n)
        return {"landing/yield_stress_cmd": self._y.copy()}

    def static_yield_stress(self, current) -> np.ndarray:
        """``tau_s(I)`` (Pa), the settled yield stress at the current ``current`` (A), clipped to [0, I_max]."""
        i = np.clip(np.asarray(current, dtype=float), 0.0, self._i_max)
        return self._scale * np.interp(i, self._currents, self._shape)

    def step(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        """Eq. 4-2 over ``[t, t + h]`` with the current held; the state arrays are updated in place."""
        target = self.static_yield_stress(inputs["landing/current_cmd"])
        decay = np.exp(-h / np.where(self._tau > 0.0, self._tau, 1.0))
        self._y[...] = np.where(self._tau > 0.0, target + (self._y - target) * decay, target)
        return {}

    def output(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        return {"landing/yield_stress_cmd": self._y.copy()}

    def kernel(self, h: float) -> kernels.Kernel:
        """The compiled step (:func:`_step_kernel`) on the lagged yield stress."""
        data = np.array([np.broadcast_to(v, (self.n,)) for v in (self._scale, self._tau, self._i_max)])
        return kernels.Kernel(_step_kernel, (self._y, data, self._currents, self._shape))

    def output_kernel(self, h: float) -> kernels.Kernel:
        return kernels.Kernel(_output_kernel, (self._y,))


def _static_table(params: Mapping) -> tuple[np.ndarray, np.ndarray]:
    """Currents ``0..I_max`` (at least to 1 A, the calibration point) and AD57's ``tau_y(B_f(I))`` there (Pa)."""
    geometry = tuple(float(params[k]) for k in ("turns", "gap", "core_radius", "flange_height", "mean_diameter",
                                                  "length", "outer_diameter"))
    return _table(geometry, max(float(np.max(params["I_max"])), 1.0))


@functools.lru_cache(maxsize=64)
def _table(geometry: tuple[float, ...], i_top: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_static_table` of one geometry (cached: 30 ms to solve, and identification resets the element for
    every parameter set); the arrays are read-only."""
    p = dict(zip(("turns", "gap", "core_radius", "flange_height", "mean_diameter", "length", "outer_diameter"),
                 geometry))
    coil_width = 0.5 * (p["mean_diameter"] - p["gap"]) - p["core_radius"]
    if p["flange_height"] > p["core_radius"] or coil_width <= 0.0:
        raise ParameterError("valve_field: the geometry needs t_b <= t_a and a coil between the core and the gap "
                             "(t_a < (d - h) / 2)")
    currents = np.linspace(0.0, i_top, _TABLE_POINTS)
    path = steel_path_length(p["length"], p["core_radius"], p["flange_height"], coil_width, p["gap"],
                             p["outer_diameter"])
    b = fluid_flux_density(currents, p["turns"], p["gap"], p["core_radius"], p["flange_height"],
                           p["mean_diameter"], path)
    shape = AD57.yield_stress(b)
    currents.flags.writeable = shape.flags.writeable = False
    return currents, shape


@kernels.kernel
def _step_kernel(state, inputs, outputs, h):
    """:meth:`ValveField.step` per batch element."""
    y, data, currents, shape = state
    cmd = inputs[0]
    for i in range(y.size):
        target = data[0, i] * np.interp(min(max(cmd[i], 0.0), data[2, i]), currents, shape)
        if data[1, i] > 0.0:
            y[i] = target + (y[i] - target) * np.exp(-h / data[1, i])
        else:
            y[i] = target


@kernels.kernel
def _output_kernel(state, inputs, outputs, h):
    """:meth:`ValveField.output`: the lagged yield stress."""
    y, out = state[0], outputs[0]
    for i in range(y.size):
        out[i] = y[i]

