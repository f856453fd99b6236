"""Displacement-controlled strut test machine: the Instron PLL25K of thesis Sec. 4.3 and the Ch. 4 programmes.

The machine moves the strut's piston on a programmed stroke ``x(t)`` (m, compression positive from full
extension, DESIGN 3) and sets the valve current ``I(t)`` (A, the Kepco amplifier's current control); it reads
the strut force on its load cell.  Its envelope (Sec. 4.3): +-25 kN, +-50 mm, +-1 m/s.  A programme that leaves
the stroke or velocity envelope is refused when it is set; a force beyond the load cell's range trips the
machine, which then holds its position with the current off and ends the run (:attr:`TestMachine.finished`), as
a servo-hydraulic controller's limit interlock does.  Displacement control is ideal (the 8400 controller's
displacement loop tracks these programmes, whose fastest is a 3 Hz half sine; the Ch. 6 rig has the servo model
with its delay and bandwidth, :mod:`hils_bridge.servo_rig`).

Programmes (``programme``, Ch. 4; every motion starts from rest at full extension, ``x = 0``):

* ``velocity_step`` (Sec. 4.4, Figs. 4-6, 4-7, 4-10): at rest until ``t_start``, then the stroke rate rises at
  ``acceleration`` to ``velocity``, holds it until ``travel`` is covered and falls back to rest; the current is
  ``current`` throughout.  With ``current_2 >= 0`` the current steps to ``current_2`` at ``t_switch`` (Fig. 4-16,
  the device time constant).
* ``stationary`` (Fig. 4-11(a)): increments of ``increment`` at ``velocity``, each followed by a dwell of
  ``dwell`` s, until ``travel``.
* ``sine`` (Figs. 4-11(b), 4-13, 4-14): ``x = A (1 - cos(2 pi f t'))`` for ``cycles`` full cycles from
  ``t' = t - t_start`` (the stroke 0..2A, mean A: a 25 mm amplitude spans the strut's 50 mm).
* ``half_sine`` (Fig. 4-15): the compression half of that cycle, ``0..2A`` in ``1 / (2 f)``, then at rest.

The velocity output is the programme's exact derivative.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from mr_core.block import Block, ParameterError, ParamSpec, column

PROGRAMMES = ("velocity_step", "stationary", "sine", "half_sine")

#: The Instron PLL25K envelope (thesis Sec. 4.3).
FORCE_LIMIT, STROKE_LIMIT, VELOCITY_LIMIT = 25e3, 50e-3, 1.0

_CH4 = "thesis Ch. 4"


def ramp_profile(t, t0, velocity, travel, acceleration):
    """Stroke and rate ``(x, x')`` of a move of ``travel`` at ``velocity`` from rest at ``t0``, the rate ramped at
    ``acceleration`` (a triangle when the travel is too short to reach the velocity); arrays broadcast."""
    t, v, d, a = np.broadcast_arrays(np.asarray(t, dtype=float) - t0, velocity, travel, acceleration)
    v = np.minimum(v, np.sqrt(a * d))              # peak rate of a triangular move
    t_ramp = v / a
    t_hold = np.where(v > 0.0, d / np.where(v > 0.0, v, 1.0) - t_ramp, 0.0)
    t_end = 2.0 * t_ramp + t_hold
    tc = np.clip(t, 0.0, t_end)
    up = np.minimum(tc, t_ramp)
    down = np.clip(tc - t_ramp - t_hold, 0.0, t_ramp)
    x = 0.5 * a * up ** 2 + v * np.clip(tc - t_ramp, 0.0, t_hold) + v * down - 0.5 * a * down ** 2
    rate = np.where(tc < t_ramp, a * tc, np.where(tc < t_ramp + t_hold, v, v - a * down))
    return x, np.where((t > 0.0) & (t < t_end), rate, 0.0)


def programme(name: str, t, p: Mapping):
    """``(x, x', I)`` of the programme ``name`` at the times ``t`` (s) for the parameters ``p``."""
    t = np.asarray(t, dtype=float)
    current = np.broadcast_to(p["current"], np.broadcast(t, p["current"]).shape)
    if name == "velocity_step":
        x, v = ramp_profile(t, p["t_start"], p["velocity"], p["travel"], p["acceleration"])
        switched = (np.asarray(p["current_2"]) >= 0.0) & (t >= p["t_switch"])
        current = np.where(switched, p["current_2"], current)
    elif name == "stationary":
        steps = np.ceil(np.asarray(p["travel"]) / p["increment"] - 1e-9)
        period = _move_time(p["increment"], p["velocity"], p["acceleration"]) + p["dwell"]
        local = np.asarray(t - p["t_start"], dtype=float)
        k = np.clip(np.floor(np.maximum(local, 0.0) / period), 0.0, steps - 1.0)
        last = np.minimum(p["increment"], p["travel"] - k * p["increment"])
        dx, v = ramp_profile(local - k * period, 0.0, p["velocity"], last, p["acceleration"])
        x = k * p["increment"] + dx
    else:
        omega = 2.0 * np.pi * p["frequency"]
        span = p["cycles"] / p["frequency"] if name == "sine" else 0.5 / p["frequency"]
        tc = np.clip(t - p["t_start"], 0.0, span)
        moving = (t > p["t_start"]) & (t - p["t_start"] < span)
        x = p["amplitude"] * (1.0 - np.cos(omega * tc))
        v = np.where(moving, p["amplitude"] * omega * np.sin(omega * tc), 0.0)
    return x, v, np.asarray(current, dtype=float)


def _move_time(travel, velocity, acceleration):
    """Duration (s) of :func:`ramp_profile`'s move."""
    v = np.minimum(velocity, np.sqrt(acceleration * travel))
    return 2.0 * v / acceleration + travel / v - v / acceleration


def envelope(name: str, p: Mapping) -> tuple[np.ndarray, np.ndarray]:
    """Largest stroke (m) and stroke rate (m/s) of the programme, per batch element."""
    if name == "velocity_step":
        return np.asarray(p["travel"]), np.minimum(p["velocity"], np.sqrt(p["acceleration"] * p["travel"]))
    if name == "stationary":
        return np.asarray(p["travel"]), np.minimum(p["velocity"], np.sqrt(p["acceleration"] * p["increment"]))
    return 2.0 * np.asarray(p["amplitude"]), 2.0 * np.pi * np.asarray(p["frequency"]) * p["amplitude"]


class TestMachine(Block):
    """Displacement-controlled test machine (thesis Sec. 4.3); see the module docstring.

    Input: ``landing/strut_force`` (N, its load cell).  Outputs: ``landing/strut_displacement`` and
    ``landing/strut_velocity`` (compression positive) and ``landing/current_cmd`` (A), the programme at the step
    end (at t0 from :meth:`reset`).
    """

    __test__ = False   # not a pytest class
    NAME = "test_machine"
    INPUTS = ("landing/strut_force",)
    OUTPUTS = ("landing/strut_displacement", "landing/strut_velocity", "landing/current_cmd")
    PARAMS = (
        ParamSpec("programme", "velocity_step", "test programme: 'velocity_step' (Sec. 4.4, Figs. 4-6, 4-10, 4-16), "
                  "'stationary' (Fig. 4-11(a)), 'sine' (Figs. 4-11(b), 4-13, 4-14), 'half_sine' (Fig. 4-15)",
                  kind="str", choices=PROGRAMMES, batchable=False),
        ParamSpec("velocity", 0.1, f"stroke rate of a velocity step or of the stationary increments ({_CH4})", "m/s",
                  1e-4, VELOCITY_LIMIT),
        ParamSpec("travel", 0.04, "stroke covered by a velocity step, or the full stroke of the stationary "
                  "increments", "m", 1e-4, STROKE_LIMIT),
        ParamSpec("acceleration", 20.0, "rate of change of the stroke rate at the start and end of a move", "m/s^2",
                  0.1, 1e3),
        ParamSpec("t_start", 0.05, "time of the first motion (the field settles at rest before it)", "s", 0.0, 1e3),
        ParamSpec("current", 0.0, "valve coil current (Ch. 4: 0-2 A)", "A", 0.0, 2.5),
        ParamSpec("current_2", -1.0, "velocity_step: current after t_switch (Fig. 4-16); < 0: no current step",
                  "A", -1.0, 2.5),
        ParamSpec("t_switch", 0.0, "velocity_step: time of the current step to current_2", "s", 0.0, 1e3),
        ParamSpec("increment", 2e-3, "stationary: stroke increment (2 mm, Fig. 4-11(a))", "m", 1e-4, STROKE_LIMIT),
        ParamSpec("dwell", 1.0, "stationary: rest after each increment (to a steady, isothermal pressure)", "s",
                  0.0, 1e4),
        ParamSpec("amplitude", 25e-3, "sine / half_sine amplitude a (25 or 10 mm in Ch. 4)", "m", 1e-4,
                  0.5 * STROKE_LIMIT),
        ParamSpec("frequency", 0.5, "sine / half_sine frequency f (0.5 or 3 Hz in Ch. 4)", "Hz", 1e-3, 100.0),
        ParamSpec("cycles", 1.0, "sine: number of full cycles", "", 0.5, 1e4),
    )

    def _reset(self, params: dict, n: int) -> dict:
        name = params["programme"]
        self._p = {k: column(v, n) for k, v in params.items() if k != "programme"}
        stroke, rate = envelope(name, self._p)
        if np.any(stroke > STROKE_LIMIT * (1 + 1e-12)):
            raise ParameterError(f"test_machine: programme {name!r} reaches a stroke of {np.max(stroke) * 1e3:.1f} mm; "
                                 f"the machine allows at most {STROKE_LIMIT * 1e3:.0f} mm (Sec. 4.3)")
        if np.any(rate > VELOCITY_LIMIT * (1 + 1e-12)):
            raise ParameterError(f"test_machine: programme {name!r} reaches {np.max(rate):.2f} m/s; the machine "
                                 f"allows at most {VELOCITY_LIMIT:.0f} m/s (Sec. 4.3)")
        self._name, self._k, self._width = name, 0, n     # (self.n is set after _reset)
        self._hold = None        # (x, 0, 0) once tripped
        self.tripped_at = None
        self._chunk = (None, 0, None)   # (h, first step, (x, x', I) of _CHUNK steps): the programme ahead
        return self._outputs(programme(name, 0.0, self._p))

    @property
    def finished(self) -> bool:
        """True once the load cell has read more than its 25 kN (the run ends, the machine holds)."""
        return self._hold is not None

    def _outputs(self, sample) -> dict:
        """The outputs of a sample ``(x, x', I)`` (scalars or ``(n,)`` arrays), or of the held position once tripped."""
        x, v, i = self._hold if self._hold is not None else sample
        n = self._width
        return {"landing/strut_displacement": np.array(np.broadcast_to(x, (n,))),
                "landing/strut_velocity": np.array(np.broadcast_to(v, (n,))),
                "landing/current_cmd": np.array(np.broadcast_to(i, (n,)))}

    def _sample(self, k: int, h: float) -> np.ndarray:
        """The programme ``(x, x', I)`` at ``t = k h``, shape ``(3, n)``, from a table computed :data:`_CHUNK` steps at
        a time (one numpy evaluation per chunk instead of one per step)."""
        step, first, table = self._chunk
        if step != h or not first <= k < first + _CHUNK:
            t = (k + np.arange(_CHUNK))[:, None] * h
            parts = programme(self._name, t, self._p)
            table = np.array([np.broadcast_to(part, (_CHUNK, self._width)) for part in parts])
            self._chunk = (h, k, table)
            first = k
        return table[:, k - first]

    def step(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        force = np.asarray(inputs["landing/strut_force"], dtype=float)
        if self._hold is None and np.any(np.abs(force) > FORCE_LIMIT):
            self._hold = (self._sample(self._k, h)[0], 0.0, 0.0)
            self.tripped_at = self._k * h
        self._k += 1
        return self._outputs(self._sample(self._k, h) if self._hold is None else None)


#: Steps of the programme table :meth:`TestMachine._sample` computes at once.
_CHUNK = 4096
