"""State estimators of a semi-active suspension ECU: what the controller gets instead of the plant's states.

A car does not measure the body, wheel and damper velocities that the control laws use
(:mod:`mr_controllers.controller`).  It has a body accelerometer (``sensors/body_imu``: the specific
force ``a_c + g``, +g at rest, REP 145, with offset, drift, noise and quantisation) and a suspension
travel sensor (``sensors/suspension_travel``: ``x_c - x_w`` with an offset, noise and 12-bit
quantisation), and it knows the damper force it commands or measures (``damper/force``).  The two
blocks here turn those into ``estimator/body_velocity``, ``estimator/wheel_velocity`` and
``estimator/damper_velocity`` (the extension rate v_c - v_w), with ``estimator/sensor_fault`` (the
plausibility below), all direct-feedthrough: the estimate at t_k uses the samples of t_k
(:meth:`~mr_core.block.Block.output`; :meth:`~mr_core.block.Block.step` then commits the update and
returns nothing).  ``damper/force`` is a :attr:`FEEDBACK` input: where the schedule has to open a loop
(estimator -> controller -> damper -> estimator) it is read one step late (:mod:`mr_sim.dataflow`); the
filtered integration does not use it at all (:attr:`DEPENDS`).

**FilteredIntegration** (``filtered_integration``): the usual ECU estimate.

* Body velocity: the accelerometer minus g through a high-pass-filtered integrator, the 2nd-order
  section ``V(s) = s / (s^2 + 2 zeta w_c s + w_c^2) A(s)`` (``w_c = 2 pi highpass_hz``, ``zeta =
  highpass_zeta``): an integrator 1/s followed by the 2nd-order high-pass ``s^2 / (s^2 + 2 zeta w_c s
  + w_c^2)``.  Its DC gain is 0, so a constant accelerometer offset is rejected and a slow drift does
  not accumulate (a random-walk bias of intensity q_b leaves a velocity error of variance
  ``q_b / (4 zeta w_c^3)``).  Relative to the true velocity the estimate is the true velocity through
  that high-pass, ``H_b(jw) = -w^2 / (w_c^2 - w^2 + 2j zeta w_c w)``: a phase *lead*
  ``phi_b = atan2(2 zeta w_c w, w^2 - w_c^2)`` and a gain ``|H_b|``.  With the defaults (0.1 Hz, zeta =
  1/sqrt(2), Butterworth: maximally flat)::

      body mode      1.27 Hz:  lead  6.39 deg,  gain 0.99998
      wheel hop     12.3  Hz:  lead  0.659 deg, gain 1.00000

  The corner is the compromise: 0.1 Hz keeps the lead at the 1.27 Hz body mode to 6 deg (0.2 Hz
  would double it to 12.9 deg and, on the Table 5-3 motorway, raise the body velocity's rms error from
  40 % to 64 %, the error being mostly the body's sub-hertz heave that the high-pass removes); a lower
  corner lets offset steps and drift die away more slowly (time constant ``1 / (zeta w_c)`` = 2.25 s
  at 0.1 Hz).
* Damper velocity: the travel differentiated through a 1st-order low-pass, ``V_d(s) = s / (tau s + 1)
  X(s)``, ``tau = 1 / (2 pi travel_lowpass_hz)``; the derivative rejects the travel offset.  Its
  phase *lag* against the true extension rate is ``atan(w tau)`` and its gain ``1 / sqrt(1 + (w
  tau)^2)``; at the default 30 Hz::

      body mode      1.27 Hz:  lag   2.42 deg,  gain 0.99911
      wheel hop     12.3  Hz:  lag  22.3  deg,  gain 0.925

  (the low-pass is what keeps the differentiated quantisation and noise of the travel sensor, about
  0.05 m/s per 12-bit step per millisecond, out of the estimate).
* Wheel velocity: body velocity - damper velocity (its phase error is a mix of the two).

Both are discretised with Tustin (the bilinear transform, no pre-warping): the trapezoidal rule is the
exact integral of a signal that is linear between samples, so the integrator has no phase error at
all (``(h/2)(z+1)/(z-1)`` is exactly -90 deg at every frequency) and the filters' responses are the
continuous ones at the warped frequency ``(2/h) tan(w h / 2)``, 0.05 % above w at 12.3 Hz and h = 1
ms, which moves the phases above by at most 0.01 deg (the damper lag at 12.3 Hz: 22.304 deg).  Both
filters start at the first sample as if the car had been at rest until then (the integrator at the
steady state of the first specific force, so an accelerometer offset causes no start-up transient; the
differentiator at zero).

**QuarterCarKalman** (``kalman``): a discrete Kalman filter on the quarter car of thesis Sec. 5.6.1
(Table 5-2, the plant's parameter names), with the damper force as known input.  Its model has seven
continuous states (:func:`quarter_car_model`)::

    s = [d, v_c, e, v_w, v_r, b, o]        d = x_c - x_w (travel)   e = x_w - z_r (tyre deflection)
    d'   = v_c - v_w                       v_r = z_r' (road velocity)
    v_c' = (-K d - F) / M_c                b   accelerometer bias (random walk, intensity q_b)
    e'   = v_w - v_r                       o   travel-sensor offset (random walk, intensity q_o)
    v_w' = (K d + F - K_w e - C_w (v_w - v_r)) / M_w
    v_r' = -beta v_r + w_r                 (1st-order Gauss-Markov road velocity)
    y_a  = f - g = LP_a[(-K d - F) / M_c] + b + n_a  (accelerometer, specific force minus g)
    y_t  = LP_t[d] + o + n_t                         (travel sensor)

and the discrete filter two more: the memories ``z_a, z_t`` of the sensors' digital first-order low-passes
``LP`` (the band limit of the sensor block, 250 Hz for the accelerometer, the ADXL355's ODR/4 two-tap mean
at 1 kHz, and 200 Hz for the travel; :func:`sensor_filter`, ``accel_bandwidth_hz`` and
``travel_bandwidth_hz``; at or above Nyquist they are off and z stays 0).  They are small but not
negligible: the two-tap mean is half a sample late, so a damper force that reverses within a step (an MR
damper switching, a friction-like force of +-1 kN) reads as a 3 m/s^2 one-sample error, and the travel
filter lags 0.8 ms, 4 noise standard deviations at a 0.1 m/s extension rate; without them the wheel and
damper velocity estimates of an on/off controlled MR damper are off by several times their size.  The
sensor noise is taken as white at the filter's output (its per-sample level; the two-tap mean correlates
neighbouring samples by 0.5, which the filter ignores).

The road model is fitted to the thesis' road PSD (Eq. 5-14, Table 5-3; default the motorway,
``C = 7e-8 m^3/cycle, w = 2.5`` at 70 mph), not to ISO 8608: at the vehicle speed V the road velocity
has the one-sided temporal PSD ``G_v(f) = (2 pi f)^2 C V^(w-1) f^-w`` (flat for w = 2, the ISO 8608
classes; f^-0.5 for the motorway), and the Gauss-Markov process, one-sided PSD ``2 q_r / (beta^2 +
(2 pi f)^2)`` with ``beta = 2 pi road_corner_hz``, is matched to it at ``road_match_hz``.  For an ISO
8608 class give ``road_roughness = G_d(n0) n0^2`` (class C: 2.56e-6) and ``road_waviness = 2``
(:func:`road_profile.psd_road.road_constants` has the numbers).  The velocity model (not a displacement
one) is deliberate: the body's long-term velocity is the road's, and a real road's sub-hertz content
(grades, a pitch that tilts the accelerometer) is what the bias state and the mean-reverting road
velocity together treat as not to be tracked.

Why the bias and offset states: the accelerometer offset (25 mg = 0.245 m/s^2) integrates to metres
per second in seconds, and a travel offset do reads as a spring force K do, i.e. as a body acceleration
``K do / M_c`` (1 mm: 0.067 m/s^2).  The filter without b and o (test_estimators.py) turns a 25 mg
offset into 5.8 m/s of body velocity in steady state and 1 mm of travel offset into 0.04 m/s, the body's
rms velocity on the motorway (on the exact model, no force uncertainty: a closed-loop mode of 8 minutes,
12 and 27 m/s); with them a constant bias and offset have no effect at all on the velocities in steady
state (zero DC gain; the slowest closed-loop mode is 22 s).  b and o are observable only together
with the dynamics (b + K o / M_c from the accelerometer at once, the split from the force balance over
the closed-loop time of the bias mode), which is why the filter's first seconds depend on its initial
covariance: the defaults say the car starts at rest (travel, velocities and tyre deflection
near their static values), as an ECU powering up at standstill does; the bias and offset start at 0
with large standard deviations (``initial_bias_std`` and ``initial_offset_std``).

Discretisation: exact, zero-order hold of the force (as the plant holds it over the step, DESIGN 4);
``Phi, Gamma = expm([[A, B], [0, 0]] h)`` and the process noise ``Q_d`` by Van Loan's method, then the
sensor filters appended (:func:`discretise`), once per step h and parameter set (cached,
:meth:`prepare`).  Measurement noise ``R = diag(accel_noise_std^2, travel_noise_std^2)`` per sample; the
defaults are the levels of the sensor block's defaults at h = 1 ms: the ADXL355's 25 ug/sqrt(Hz) to
Nyquist through its 250 Hz (ODR/4) two-tap low-pass, ``25 ug sqrt(250 Hz)`` = 3.9e-3 m/s^2; the travel
sensor's 1 um/sqrt(Hz) through its 200 Hz low-pass, 1.45e-5 m, with the 12-bit quantisation over +-0.1 m,
LSB/sqrt(12) = 1.41e-5 m: 2.0e-5 m.  The bias walk's default, 1e-4 m/s^2/sqrt(s), is the sensor's
assumed drift of 10 ug/sqrt(s).

Force uncertainty: with exact data the model trusts ``a_c = (-K d - F) / M_c`` to the accelerometer's
4 mg, so the accelerometer doubles as a 0.06 mm travel sensor, and any error of the known force or of
the model (a passenger: M_c 10 % off) reads as travel.  ``force_uncertainty`` (default 10 N per step)
adds the error of F as process noise ``Gamma Gamma^T sigma^2`` and accelerometer noise ``(c0 sigma /
M_c)^2`` (their correlation ignored).  Measured on the motorway (30 s, after 5 s) with the sensor block
and an on/off skyhook MR damper (true states in the loop), body/wheel/damper velocity errors in % rms:
exact model 8.8/6.4/6.8 at 0 N, 9.2/6.6/7.0 at 10 N; plant M_c = 330 kg: 13/73/93 at 0 N, 9.2/6.8/7.2 at
10 N; plant K = 22 kN/m: 50/21/7 at 0 N, 22/10/7 at 10 N (at 30 N 15/8/7, but 12/7/7 on the exact
model).  The passive car (C_p = 2 kNs/m) with the sensor block: 8.8/10.9/9.5 at 10 N.

Realtime cost: for the first ``start_s`` seconds the time-varying Kalman gain of the covariance
recursion from the initial covariance (Joseph form) is applied from a table precomputed per step
(shared by the batch elements with equal parameters, :func:`kalman_designs`; it stops early once the
gain equals the steady-state one to 1e-12), then the steady-state gain from the DARE
(:func:`scipy.linalg.solve_discrete_are`).  So a step is a fixed set of matrix-vector products:
``s+ = s- + K_k (y - H s- - D F)`` (the estimate at t_k, the outputs) and ``s-_{k+1} = Phi s+ + Gamma F``.

**Plausibility** (both blocks): before the estimate uses a sample it is checked, per batch element:

* stuck: the raw accelerometer value exactly unchanged for ``stuck_samples`` consecutive samples (a
  live sensor with a 3.9 ug LSB and about 400 ug of noise repeats a value with a probability of about
  0.4 %, so 20 in a row never happen).  The travel sensor is not checked for it: with 49 um steps it
  repeats whenever the car stands still.
* saturated: ``|f| >= saturation_level`` (default 99 % of the 2.048 g range) for ``saturation_samples``
  consecutive samples (a pothole may clip a few samples; a sensor pinned at its rail stays there).
* dropout: the accelerometer reading exactly 0 (a dead digital interface returns zeros, as the sensor
  block models it: a specific force of 0 is free fall, which a car body on its wheels never shows to
  within an LSB), or a non-finite value of an input the block uses (the accelerometer, the travel, and
  for the Kalman filter the damper force).  Detected at once.

A fault is latched until :meth:`reset`.  From the sample that completes the detection on, the three
estimates of that element are 0 (withheld: a non-finite value would not cross the graph's nodes, DESIGN 7,
so the code, not the value, says the estimate is not available), ``estimator/sensor_fault`` carries
the fault's code (0 none, 1 stuck, 2 saturated, 3 dropout: :data:`mr_core.topics.SENSOR_FAULTS`, which
the controller reads to fall back to its passive current), and its estimator state is frozen: detection
comes first, so a NaN never reaches the filter state.  :attr:`fault` ((n,) int, the same codes; names
:data:`FAULT_NAMES`, :attr:`fault_name`), :attr:`fault_step` (the step index of detection, -1 none) and
:attr:`fault_time` (s since reset, NaN none) are for the node's /diagnostics.

Compiled kernels (:mod:`mr_core.kernels`): :meth:`kernel` (the step, committing the state) and
:meth:`output_kernel` (the estimates, state unchanged) work on the block's own arrays, so the numpy
path continues where a compiled run stopped.  The filtered integration's law (:func:`fi_law`) and the
plausibility check (:func:`plausibility`) are one jitable implementation for both paths (bit-identical);
the Kalman filter's matrix products are einsum in numpy and loops in the kernel (equal to rounding,
~1e-14 of the signal).  The gain tables' covariance recursion is compiled too (:func:`_riccati_kernel`),
or batched numpy without numba (the same to ~1e-14).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from mr_core import kernels
from mr_core.block import Block, ParameterError, ParamSpec, as_batch, column
from mr_core.topics import SENSOR_FAULTS

G = 9.80665
"""Standard gravity [m/s^2]: the accelerometer reads +g at rest (REP 145)."""

ACCEL_RANGE = 2.048 * G
"""Full scale of the body accelerometer (ADXL355 +-2.048 g range) [m/s^2]."""

INPUTS = ("sensors/body_imu", "sensors/suspension_travel", "damper/force")
ESTIMATES = ("estimator/body_velocity", "estimator/wheel_velocity", "estimator/damper_velocity")
FAULT_TOPIC = "estimator/sensor_fault"
OUTPUTS = (*ESTIMATES, FAULT_TOPIC)

FAULT_NAMES = SENSOR_FAULTS
"""Names of the :attr:`_Estimator.fault` codes (:data:`mr_core.topics.SENSOR_FAULTS`, the codes of
``estimator/sensor_fault``): none, stuck, saturated, dropout."""
OK, STUCK, SATURATED, DROPOUT = (FAULT_NAMES.index(name) for name in ("none", "stuck", "saturated", "dropout"))

MAX_TABLE_BYTES = 512 * 2**20
"""Largest time-varying gain table :class:`QuarterCarKalman` builds (NX * 2 * 8 = 144 bytes per step and parameter
set: 4.3 MB for 30 s at 1 ms)."""

PLAUSIBILITY_PARAMS = (
    ParamSpec("stuck_samples", 20, "a stuck accelerometer: this many consecutive samples with exactly the same raw "
              "value (a live ADXL355-class sensor never repeats that long)", unit="samples", lo=2, hi=1e6,
              kind="int"),
    ParamSpec("saturation_level", 0.99 * ACCEL_RANGE, "a saturated accelerometer: |specific force| at or above this "
              "(default 99 % of the 2.048 g range)", unit="m/s^2", lo=0.1, hi=1e4),
    ParamSpec("saturation_samples", 10, "a saturated accelerometer: this many consecutive samples at or above "
              "saturation_level (a pothole clips a few; a sensor pinned at its rail stays there)", unit="samples",
              lo=1, hi=1e6, kind="int"),
)


# ---------------------------------------------------------------------------------------------- plausibility
@kernels.jitable
def plausibility(f, bad, last, run, sat, fault, stuck_n, level, sat_n):
    """The fault code of a sample and the updated counters: ``(code, run, sat)``.

    ``f`` the raw specific force, ``bad`` true if an input the block uses is not finite, ``last`` the
    previous raw value, ``run`` the length of the run of identical values up to it, ``sat`` the number of
    consecutive samples at or above ``level``, ``fault`` the latched code.  A latched fault stays; else
    dropout (``bad``, or ``f`` exactly 0: an interface reading zeros), saturation (``sat >= sat_n``, before
    stuck: a sensor stuck at its rail is saturated), stuck (``run >= stuck_n``) or ok.  Elementwise: ``(n,)``
    arrays in numpy, scalars in a kernel.
    """
    run = kernels.where(f == last, run + 1, 1)
    sat = kernels.where(np.abs(f) >= level, sat + 1, 0)
    code = kernels.where(fault != OK, fault, kernels.where(bad | (f == 0.0), DROPOUT, kernels.where(
        sat >= sat_n, SATURATED, kernels.where(run >= stuck_n, STUCK, OK))))
    return code, run, sat


class _Estimator(Block):
    """Shared part of the estimators: the interface, the plausibility state and its bookkeeping."""

    INPUTS = INPUTS
    OUTPUTS = OUTPUTS
    FEEDTHROUGH = OUTPUTS
    FEEDBACK = ("damper/force",)
    fault_names = FAULT_NAMES
    #: Inputs whose non-finite values are a dropout.
    _USED: tuple[str, ...] = INPUTS

    def _reset_plausibility(self, params: dict, n: int) -> None:
        self._stuck_n = column(params["stuck_samples"], n)
        self._level = column(params["saturation_level"], n)
        self._sat_n = column(params["saturation_samples"], n)
        self._last = np.full(n, np.nan)
        self._run = np.zeros(n, dtype=np.int64)
        self._sat = np.zeros(n, dtype=np.int64)
        self._k = np.zeros(n, dtype=np.int64)  # steps since reset
        self.fault = np.zeros(n, dtype=np.int64)
        self.fault_step = np.full(n, -1, dtype=np.int64)
        self.fault_time = np.full(n, np.nan)

    @property
    def fault_name(self) -> tuple[str, ...]:
        """The fault of each batch element by name."""
        return tuple(FAULT_NAMES[int(c)] for c in self.fault)

    def _inputs(self, inputs: Mapping[str, np.ndarray]) -> tuple[np.ndarray, ...]:
        return tuple(as_batch(inputs[t], self.n) for t in INPUTS)

    def _check(self, f: np.ndarray, used: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        bad = np.zeros(self.n, dtype=bool)
        for x in used:
            bad |= ~np.isfinite(x)
        return plausibility(f, bad, self._last, self._run, self._sat, self.fault, self._stuck_n, self._level,
                            self._sat_n)

    def _commit(self, f: np.ndarray, code: np.ndarray, run: np.ndarray, sat: np.ndarray, h: float) -> None:
        new = (code != OK) & (self.fault == OK)
        self.fault_step[new] = self._k[new]
        self.fault_time[new] = self._k[new] * h
        self.fault[:] = code
        self._last[:] = f
        self._run[:] = run
        self._sat[:] = sat
        self._k += 1

    def _plausibility_state(self) -> tuple:
        return (self._last, self._run, self._sat, self.fault, self.fault_step, self.fault_time, self._k,
                self._stuck_n, self._level, self._sat_n)

    @staticmethod
    def _rest(n: int) -> dict:
        """The outputs at rest (the reset values a token on them carries)."""
        return {t: np.zeros(n) for t in OUTPUTS}

    @staticmethod
    def _masked(code: np.ndarray, v_c: np.ndarray, v_w: np.ndarray, v_d: np.ndarray) -> dict:
        bad = code != OK
        out = {t: np.where(bad, 0.0, x) for t, x in zip(ESTIMATES, (v_c, v_w, v_d))}
        out[FAULT_TOPIC] = code.astype(float)
        return out


# ------------------------------------------------------------------------------------- filtered integration
@kernels.jitable
def fi_law(u, tr, p, v, u_prev, tr_prev, vd, started, a11, a12, a21, a22, b1, b2, alpha, beta, w2):
    """One Tustin step of the filtered integration: ``(p, v, vd)`` at t_k from the state at t_{k-1}.

    ``u = f - g`` and ``tr`` the samples of t_k; ``p, v`` the high-pass integrator's states (a high-passed
    displacement and the body velocity), ``u_prev, tr_prev`` the samples of t_{k-1}, ``vd`` the damper
    velocity; ``started`` 0 before the first sample, which then starts the filters at rest (``p = u / w_c^2,
    v = 0``: the steady state of a constant specific force; ``vd = 0``).  ``a.., b..`` the Tustin matrices of
    ``[p, v]' = [[0, 1], [-w_c^2, -2 zeta w_c]] [p, v] + [0, 1] u``, ``alpha, beta`` those of the
    differentiator ``vd_k = alpha vd_{k-1} + beta (tr_k - tr_{k-1})``.  Elementwise (numpy and kernels).
    """
    on = started != 0
    p0 = kernels.where(on, p, u / w2)
    v0 = kernels.where(on, v, 0.0)
    s = kernels.where(on, u_prev, u) + u
    d0 = kernels.where(on, vd, 0.0)
    t0 = kernels.where(on, tr_prev, tr)
    return a11 * p0 + a12 * v0 + b1 * s, a21 * p0 + a22 * v0 + b2 * s, alpha * d0 + beta * (tr - t0)


class FilteredIntegration(_Estimator):
    """The usual ECU estimate: high-pass-filtered integration of the accelerometer, low-pass-filtered
    differentiation of the travel (module docstring)."""

    NAME = "filtered_integration"
    #: It does not use the damper force.
    DEPENDS = {t: ("sensors/body_imu", "sensors/suspension_travel") for t in OUTPUTS}
    _USED = ("sensors/body_imu", "sensors/suspension_travel")
    PARAMS = (
        ParamSpec("highpass_hz", 0.1, "corner of the 2nd-order high-pass of the integrated accelerometer (phase "
                  "lead 6.4 deg at the 1.27 Hz body mode at 0.1 Hz, zeta 0.707)", unit="Hz", lo=0.005, hi=5.0),
        ParamSpec("highpass_zeta", 1.0 / np.sqrt(2.0), "damping ratio of that high-pass (0.707: Butterworth)",
                  lo=0.1, hi=5.0),
        ParamSpec("travel_lowpass_hz", 30.0, "corner of the 1st-order low-pass of the differentiated travel (lag "
                  "22 deg at the 12.3 Hz wheel hop at 30 Hz)", unit="Hz", lo=0.5, hi=1e4),
        *PLAUSIBILITY_PARAMS,
    )

    def _reset(self, params: dict, n: int) -> dict:
        self._reset_plausibility(params, n)
        self._x = np.zeros((n, 2))  # [p, v] at the last committed step
        self._u = np.zeros(n)  # f - g of the last committed step
        self._tr = np.zeros(n)  # travel of the last committed step
        self._vd = np.zeros(n)  # damper velocity estimate of the last committed step
        self._started = np.zeros(n, dtype=np.int64)
        self._designs: dict[float, tuple[np.ndarray, ...]] = {}
        return self._rest(n)

    def prepare(self, h: float) -> None:
        """Compute the Tustin coefficients for ``h``."""
        self._design(h)

    def _design(self, h: float) -> tuple[np.ndarray, ...]:
        """``(a11, a12, a21, a22, b1, b2, alpha, beta, w_c^2)``, ``(n,)`` each, for the step ``h`` (cached)."""
        if h not in self._designs:
            if not h > 0.0:
                raise ValueError(f"{self.NAME}: step h = {h!r} s; allowed: > 0")
            p, n = self.params, self.n
            wc = 2.0 * np.pi * column(p["highpass_hz"], n)
            zeta = column(p["highpass_zeta"], n)
            A = np.zeros((n, 2, 2))
            A[:, 0, 1] = 1.0
            A[:, 1, 0] = -wc**2
            A[:, 1, 1] = -2.0 * zeta * wc
            eye = np.eye(2)
            inv = np.linalg.inv(eye - 0.5 * h * A)
            Ad = inv @ (eye + 0.5 * h * A)
            Bd = inv[:, :, 1] * (0.5 * h)  # inv @ [0, 1] h/2
            tau = 1.0 / (2.0 * np.pi * column(p["travel_lowpass_hz"], n))
            alpha = (2.0 * tau - h) / (2.0 * tau + h)
            beta = 2.0 / (2.0 * tau + h)
            self._designs[h] = tuple(np.ascontiguousarray(a) for a in (
                Ad[:, 0, 0], Ad[:, 0, 1], Ad[:, 1, 0], Ad[:, 1, 1], Bd[:, 0], Bd[:, 1], alpha, beta, wc**2))
        return self._designs[h]

    def _law(self, f, tr, h):
        return fi_law(f - G, tr, self._x[:, 0], self._x[:, 1], self._u, self._tr, self._vd, self._started,
                      *self._design(h))

    def output(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        """The estimates at t_k from the samples of t_k (0 for a faulted element); the state is unchanged."""
        f, tr, _ = self._inputs(inputs)
        code, _, _ = self._check(f, (f, tr))
        _, v, vd = self._law(f, tr, h)
        return self._masked(code, v, v - vd, vd)

    def step(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        """Check the samples of t_k, then commit the filters' update where they are plausible."""
        f, tr, _ = self._inputs(inputs)
        code, run, sat = self._check(f, (f, tr))
        p, v, vd = self._law(f, tr, h)
        ok = code == OK
        self._x[ok, 0] = p[ok]
        self._x[ok, 1] = v[ok]
        self._vd[ok] = vd[ok]
        self._u[ok] = f[ok] - G
        self._tr[ok] = tr[ok]
        self._started[ok] = 1
        self._commit(f, code, run, sat, h)
        return {}

    def _kernel_state(self, h: float) -> tuple:
        return (self._x, self._u, self._tr, self._vd, self._started, *self._plausibility_state(), *self._design(h))

    def kernel(self, h: float) -> kernels.Kernel:
        """The compiled :meth:`step` (:func:`_fi_step_kernel`) on the block's arrays."""
        return kernels.Kernel(_fi_step_kernel, self._kernel_state(h))

    def output_kernel(self, h: float) -> kernels.Kernel:
        """The compiled :meth:`output` (:func:`_fi_output_kernel`), state unchanged."""
        return kernels.Kernel(_fi_output_kernel, self._kernel_state(h))


@kernels.kernel
def _fi_output_kernel(state, inputs, outputs, h):
    """:meth:`FilteredIntegration.output` per batch element (compiled by numba)."""
    (x, u_prev, tr_prev, vd_prev, started, last, run, sat, fault, fault_step, fault_time, k, stuck_n, level, sat_n,
     a11, a12, a21, a22, b1, b2, alpha, beta, w2) = state
    f_in, tr_in, _ = inputs
    out_c, out_w, out_d, out_f = outputs
    for i in range(x.shape[0]):
        f, tr = f_in[i], tr_in[i]
        bad = not (np.isfinite(f) and np.isfinite(tr))
        code, _, _ = plausibility(f, bad, last[i], run[i], sat[i], fault[i], stuck_n[i], level[i], sat_n[i])
        _, v, vd = fi_law(f - G, tr, x[i, 0], x[i, 1], u_prev[i], tr_prev[i], vd_prev[i], started[i], a11[i],
                          a12[i], a21[i], a22[i], b1[i], b2[i], alpha[i], beta[i], w2[i])
        out_f[i] = code
        if code != OK:
            out_c[i] = out_w[i] = out_d[i] = 0.0
        else:
            out_c[i] = v
            out_w[i] = v - vd
            out_d[i] = vd


@kernels.kernel
def _fi_step_kernel(state, inputs, outputs, h):
    """:meth:`FilteredIntegration.step` per batch element (compiled by numba)."""
    (x, u_prev, tr_prev, vd_prev, started, last, run, sat, fault, fault_step, fault_time, k, stuck_n, level, sat_n,
     a11, a12, a21, a22, b1, b2, alpha, beta, w2) = state
    f_in, tr_in, _ = inputs
    for i in range(x.shape[0]):
        f, tr = f_in[i], tr_in[i]
        bad = not (np.isfinite(f) and np.isfinite(tr))
        code, r, s = plausibility(f, bad, last[i], run[i], sat[i], fault[i], stuck_n[i], level[i], sat_n[i])
        if code == OK:
            p, v, vd = fi_law(f - G, tr, x[i, 0], x[i, 1], u_prev[i], tr_prev[i], vd_prev[i], started[i], a11[i],
                              a12[i], a21[i], a22[i], b1[i], b2[i], alpha[i], beta[i], w2[i])
            x[i, 0] = p
            x[i, 1] = v
            vd_prev[i] = vd
            u_prev[i] = f - G
            tr_prev[i] = tr
            started[i] = 1
        elif fault[i] == OK:
            fault_step[i] = k[i]
            fault_time[i] = k[i] * h
        fault[i] = code
        last[i] = f
        run[i] = r
        sat[i] = s
        k[i] += 1


# ----------------------------------------------------------------------------------------------- Kalman filter
NC = 7
"""States of the continuous model (:func:`quarter_car_model`): travel, body velocity, tyre deflection, wheel
velocity, road velocity, accelerometer bias, travel offset."""
NX = NC + 2
"""States of the discrete filter: the continuous ones and the memories of the two sensors' digital low-passes."""
STATES = ("travel", "body_velocity", "tyre_deflection", "wheel_velocity", "road_velocity", "accel_bias",
          "travel_offset", "accel_filter", "travel_filter")

MASS = dict(unit="kg", lo=1e-3, hi=1e5)
STIFF = dict(unit="N/m", lo=1.0, hi=1e9)

#: The parameters :func:`kalman_design` depends on, in its argument order.
DESIGN_PARAMS = ("M_c", "M_w", "K", "K_w", "C_w", "road_roughness", "road_waviness", "speed", "road_corner_hz",
                 "road_match_hz", "accel_noise_std", "travel_noise_std", "accel_bias_walk", "travel_offset_walk",
                 "initial_travel_std", "initial_velocity_std", "initial_tyre_std", "initial_bias_std",
                 "initial_offset_std", "start_s", "accel_bandwidth_hz", "travel_bandwidth_hz", "force_uncertainty")


def sensor_filter(bandwidth_hz: float, h: float) -> tuple[float, float, float]:
    """``(c0, alpha, p)`` of a sensor's first-order digital low-pass in the state form ``y_k = c0 u_k + z_k``,
    ``z_{k+1} = alpha u_k + p z_k``.

    The Tustin transform of ``1 / (1 + s / (2 pi fc))`` prewarped at fc, as the sensor block band-limits its
    channels: ``K = tan(pi fc h)``, ``c0 = K / (1 + K)``, ``p = (1 - K) / (1 + K)``, ``alpha = c0 (1 + p)``
    (``y_k = c0 (u_k + u_{k-1}) + p y_{k-1}``; at fc = 1 / (4 h), the ADXL355's ODR / 4, the two-tap mean).  At or
    above the Nyquist frequency ``1 / (2 h)``: no filter, ``(1, 0, 0)``.
    """
    if bandwidth_hz >= 0.5 / h:
        return 1.0, 0.0, 0.0
    k = np.tan(np.pi * bandwidth_hz * h)
    c0, p = k / (1.0 + k), (1.0 - k) / (1.0 + k)
    return c0, c0 * (1.0 + p), p


def quarter_car_model(M_c, M_w, K, K_w, C_w, road_roughness, road_waviness, speed, road_corner_hz, road_match_hz,
                      accel_bias_walk, travel_offset_walk):
    """The continuous model of the module docstring: ``(A, B, H, D, Qc)`` for one parameter set.

    ``s' = A s + B F + w`` with ``E[w w^T] = Qc delta``; ``y = H s + D F`` (accelerometer minus g, travel).
    """
    beta = 2.0 * np.pi * road_corner_hz
    w_m = 2.0 * np.pi * road_match_hz
    g_v = w_m**2 * road_roughness * speed ** (road_waviness - 1.0) * road_match_hz**-road_waviness
    q_r = 0.5 * g_v * (beta**2 + w_m**2)  # one-sided 2 q_r / (beta^2 + w^2) = G_v at road_match_hz
    A = np.zeros((NC, NC))
    A[0, 1], A[0, 3] = 1.0, -1.0
    A[1, 0] = -K / M_c
    A[2, 3], A[2, 4] = 1.0, -1.0
    A[3, 0], A[3, 2], A[3, 3], A[3, 4] = K / M_w, -K_w / M_w, -C_w / M_w, C_w / M_w
    A[4, 4] = -beta
    B = np.zeros(NC)
    B[1], B[3] = -1.0 / M_c, 1.0 / M_w
    H = np.zeros((2, NC))
    H[0, 0], H[0, 5] = -K / M_c, 1.0
    H[1, 0], H[1, 6] = 1.0, 1.0
    D = np.array([-1.0 / M_c, 0.0])
    Qc = np.diag([0.0, 0.0, 0.0, 0.0, q_r, accel_bias_walk**2, travel_offset_walk**2])
    return A, B, H, D, Qc


def discretise(h: float, values: tuple[float, ...]) -> tuple[np.ndarray, ...]:
    """The discrete filter of one parameter set (``values`` in :data:`DESIGN_PARAMS` order) for the step ``h``:
    ``(Phi, Gamma, H, D, Q_d, R, K_inf, P_0)`` on the :data:`NX` states.

    The continuous model's ``Phi, Gamma = expm([[A, B], [0, 0]] h)`` (the force held over the step) and ``Q_d``
    by Van Loan's method, augmented with the two sensor filters (:func:`sensor_filter`) driven by the noise-free
    part of their channels: the accelerometer's by the body acceleration ``(-K d - F) / M_c`` (the bias passes a
    unit-DC-gain filter unchanged and stays outside), the travel sensor's by ``d``; ``K_inf`` the gain of the
    DARE's prior covariance, ``P_0`` the initial covariance (the road velocity at its stationary variance).
    """
    p = dict(zip(DESIGN_PARAMS, values))
    A, B, Hc, _, Qc = quarter_car_model(*(p[k] for k in DESIGN_PARAMS[:10]), p["accel_bias_walk"],
                                        p["travel_offset_walk"])
    M = np.zeros((NC + 1, NC + 1))
    M[:NC, :NC], M[:NC, NC] = A, B
    E = expm(M * h)
    V = np.zeros((2 * NC, 2 * NC))  # Van Loan: expm([[-A, Qc], [0, A^T]] h) = [[., Phi^-1 Qd], [0, Phi^T]]
    V[:NC, :NC], V[:NC, NC:], V[NC:, NC:] = -A, Qc, A.T
    EV = expm(V * h)
    ca, aa, pa = sensor_filter(p["accel_bandwidth_hz"], h)
    ct, at, pt = sensor_filter(p["travel_bandwidth_hz"], h)
    spring, force = -p["K"] / p["M_c"], -1.0 / p["M_c"]  # body acceleration = spring d + force F
    Phi = np.zeros((NX, NX))
    Phi[:NC, :NC] = E[:NC, :NC]
    Phi[NC, 0], Phi[NC, NC] = aa * spring, pa
    Phi[NC + 1, 0], Phi[NC + 1, NC + 1] = at, pt
    Gam = np.zeros(NX)
    Gam[:NC], Gam[NC] = E[:NC, NC], aa * force
    Qd = np.zeros((NX, NX))
    Qd[:NC, :NC] = EV[NC:, NC:].T @ EV[:NC, NC:]
    Qd = 0.5 * (Qd + Qd.T) + p["force_uncertainty"] ** 2 * np.outer(Gam, Gam)
    H = np.zeros((2, NX))
    H[0, 0], H[0, 5], H[0, NC] = ca * spring, 1.0, 1.0
    H[1, 0], H[1, 6], H[1, NC + 1] = ct, 1.0, 1.0
    D = np.array([ca * force, 0.0])
    R = np.diag([p["accel_noise_std"] ** 2 + (D[0] * p["force_uncertainty"]) ** 2, p["travel_noise_std"] ** 2])
    try:
        P = solve_discrete_are(Phi.T, H.T, Qd, R)
        K_inf = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    except (np.linalg.LinAlgError, ValueError) as err:
        raise ParameterError(f"kalman: no steady-state Kalman gain for these parameters at h = {h!r} s ({err})"
                             ) from None
    if not np.all(np.isfinite(K_inf)):
        raise ParameterError(f"kalman: no finite steady-state Kalman gain for these parameters at h = {h!r} s")
    road_var = Qc[4, 4] / (4.0 * np.pi * p["road_corner_hz"])  # the road velocity's stationary variance q_r / 2 beta
    travel_var = p["initial_travel_std"] ** 2
    P0 = np.diag([travel_var, p["initial_velocity_std"] ** 2, p["initial_tyre_std"] ** 2,
                  p["initial_velocity_std"] ** 2, road_var, p["initial_bias_std"] ** 2, p["initial_offset_std"] ** 2,
                  (aa * spring) ** 2 * travel_var, at**2 * travel_var])
    return Phi, Gam, H, D, Qd, R, K_inf, P0


def gain_tables(phi, qd, hm, r, p0, k_inf, steps) -> tuple[np.ndarray, np.ndarray]:
    """The time-varying gains of ``m`` filters (stacked ``(m, ...)`` arrays of :func:`discretise`) for ``steps``
    ``(m,)`` steps: ``(table (m, max steps, NX, 2), length (m,))``.

    The covariance recursion from ``P_0``: ``K_k = P_k H^T (H P_k H^T + R)^-1``, the measurement update in
    Joseph form, ``P_{k+1} = Phi P+ Phi^T + Q_d``; a filter's table ends early (``length``) once its gain equals
    ``K_inf`` to 1e-12 of each column's largest entry.  Compiled (:func:`_riccati_kernel`) where numba is
    available, else the same recursion in numpy, all filters at once.
    """
    m = phi.shape[0]
    table = np.zeros((m, int(max(steps, default=0)), NX, 2))
    length = np.asarray(steps, dtype=np.int64).copy()
    if table.shape[1] == 0:
        return table, length
    if kernels.ENABLED:
        _riccati_kernel.compiled(*(np.ascontiguousarray(a, dtype=float) for a in (phi, qd, hm, r, p0, k_inf)),
                                 length, table)
        return table, length
    scale = np.abs(k_inf).max(axis=1, keepdims=True)
    eye = np.eye(NX)
    P = p0.copy()
    live = np.ones(m, dtype=bool)
    ht = np.swapaxes(hm, 1, 2)
    for k in range(table.shape[1]):
        live &= k < length
        if not live.any():
            break
        pht = P @ ht
        gain = pht @ np.linalg.inv(hm @ pht + r)
        table[live, k] = gain[live]
        done = live & np.all(np.abs(gain - k_inf) <= 1e-12 * scale, axis=(1, 2))
        length[done] = k
        live &= ~done
        ikh = eye - gain @ hm
        P = ikh @ P @ np.swapaxes(ikh, 1, 2) + gain @ r @ np.swapaxes(gain, 1, 2)  # Joseph form
        P = phi @ P @ np.swapaxes(phi, 1, 2) + qd
        P = 0.5 * (P + np.swapaxes(P, 1, 2))
    return table, length


@kernels.kernel
def _riccati_kernel(phi, qd, hm, r, p0, k_inf, length, table):
    """:func:`gain_tables` per filter (compiled by numba): fills ``table`` and cuts ``length`` where converged."""
    nx = phi.shape[1]
    P = np.empty((nx, nx))
    T = np.empty((nx, nx))
    A = np.empty((nx, nx))
    gain = np.empty((nx, 2))
    for j in range(phi.shape[0]):
        P[:, :] = p0[j]
        s0 = 0.0
        s1 = 0.0
        for a in range(nx):
            s0 = max(s0, abs(k_inf[j, a, 0]))
            s1 = max(s1, abs(k_inf[j, a, 1]))
        for k in range(length[j]):
            # S = H P H^T + R and the gain P H^T S^-1
            for a in range(nx):
                for c in range(2):
                    acc = 0.0
                    for b in range(nx):
                        acc += P[a, b] * hm[j, c, b]
                    gain[a, c] = acc  # P H^T for now
            S00, S01, S10, S11 = r[j, 0, 0], r[j, 0, 1], r[j, 1, 0], r[j, 1, 1]
            for b in range(nx):
                S00 += hm[j, 0, b] * gain[b, 0]
                S01 += hm[j, 0, b] * gain[b, 1]
                S10 += hm[j, 1, b] * gain[b, 0]
                S11 += hm[j, 1, b] * gain[b, 1]
            det = S00 * S11 - S01 * S10
            i00, i01, i10, i11 = S11 / det, -S01 / det, -S10 / det, S00 / det
            same = True
            for a in range(nx):
                g0 = gain[a, 0] * i00 + gain[a, 1] * i10
                g1 = gain[a, 0] * i01 + gain[a, 1] * i11
                gain[a, 0] = g0
                gain[a, 1] = g1
                table[j, k, a, 0] = g0
                table[j, k, a, 1] = g1
                same = same and abs(g0 - k_inf[j, a, 0]) <= 1e-12 * s0 and abs(g1 - k_inf[j, a, 1]) <= 1e-12 * s1
            if same:
                length[j] = k
                break
            # Joseph form: P+ = (I - K H) P (I - K H)^T + K R K^T
            for a in range(nx):
                for b in range(nx):
                    A[a, b] = (1.0 if a == b else 0.0) - gain[a, 0] * hm[j, 0, b] - gain[a, 1] * hm[j, 1, b]
            for a in range(nx):
                for b in range(nx):
                    acc = 0.0
                    for c in range(nx):
                        acc += A[a, c] * P[c, b]
                    T[a, b] = acc
            for a in range(nx):
                for b in range(nx):
                    acc = 0.0
                    for c in range(nx):
                        acc += T[a, c] * A[b, c]
                    for c in range(2):
                        for d in range(2):
                            acc += gain[a, c] * r[j, c, d] * gain[b, d]
                    P[a, b] = acc
            # P = Phi P+ Phi^T + Q_d, symmetrised
            for a in range(nx):
                for b in range(nx):
                    acc = 0.0
                    for c in range(nx):
                        acc += phi[j, a, c] * P[c, b]
                    T[a, b] = acc
            for a in range(nx):
                for b in range(a, nx):
                    acc = 0.0
                    acc2 = 0.0
                    for c in range(nx):
                        acc += T[a, c] * phi[j, b, c]
                        acc2 += T[b, c] * phi[j, a, c]
                    A[a, b] = 0.5 * (acc + acc2) + 0.5 * (qd[j, a, b] + qd[j, b, a])
                    A[b, a] = A[a, b]
            P[:, :] = A


#: :func:`kalman_designs`' cache: (h, values) -> design, least recently used first, within :data:`CACHE_BYTES`.
_CACHE: OrderedDict[tuple, tuple[np.ndarray, ...]] = OrderedDict()
CACHE_BYTES = 256 * 2**20
"""Memory the cached designs (mostly their gain tables) may hold."""


def kalman_designs(h: float, rows) -> list[tuple[np.ndarray, ...]]:
    """The discrete filters of the parameter sets ``rows`` (each in :data:`DESIGN_PARAMS` order) for the step
    ``h``: per set ``(Phi, Gamma, H, D, K_inf, K_table)``, read-only.

    ``K_table[k]`` is the gain of step k < ``start_s / h`` (:func:`gain_tables`), cut where it has converged
    to ``K_inf``.  Cached (blocks and batch elements with equal parameters share one design); the tables of
    the sets not cached yet are computed together.
    """
    keys = [(float(h), tuple(float(v) for v in row)) for row in rows]
    fresh: dict[tuple, tuple[np.ndarray, ...]] = {}
    missing = list(dict.fromkeys(key for key in keys if key not in _CACHE))
    if missing:
        parts = [discretise(*key) for key in missing]
        steps = [int(round(dict(zip(DESIGN_PARAMS, key[1]))["start_s"] / h)) for key in missing]
        need = sum(steps) * NX * 2 * 8
        if need > MAX_TABLE_BYTES:
            raise ParameterError(f"kalman: start_s / h = {max(steps)} steps of time-varying gain for {len(steps)} "
                                 f"parameter set(s) would take {need / 2**20:.0f} MB (at most "
                                 f"{MAX_TABLE_BYTES / 2**20:.0f} MB); give a shorter start_s or a longer step")
        phi, gam, hm, dm, qd, r, k_inf, p0 = (np.stack([part[i] for part in parts]) for i in range(8))
        table, length = gain_tables(phi, qd, hm, r, p0, k_inf, steps)
        for j, key in enumerate(missing):
            design = tuple(np.ascontiguousarray(a) for a in (phi[j], gam[j], hm[j], dm[j], k_inf[j],
                                                               table[j, :length[j]]))
            for a in design:
                a.flags.writeable = False
            fresh[key] = _CACHE[key] = design
    designs = [fresh.get(key) or _CACHE[key] for key in keys]  # before any eviction below
    for key in keys:
        _CACHE.move_to_end(key)
    while len(_CACHE) > 1 and sum(d[5].nbytes for d in _CACHE.values()) > CACHE_BYTES:
        _CACHE.popitem(last=False)
    return designs


def kalman_design(h: float, values) -> tuple[np.ndarray, ...]:
    """:func:`kalman_designs` of one parameter set."""
    return kalman_designs(h, [values])[0]


class QuarterCarKalman(_Estimator):
    """Kalman filter on the Table 5-2 quarter car (seven states and the two sensor filters' memories) with the
    damper force as known input (module docstring): time-varying gain from a table for ``start_s``, then the
    DARE's steady-state gain."""

    NAME = "kalman"
    PARAMS = (
        ParamSpec("M_c", 300.0, "body mass of the filter's quarter car (Table 5-2)", **MASS),
        ParamSpec("M_w", 35.0, "wheel assembly mass (Table 5-2)", **MASS),
        ParamSpec("K", 20000.0, "suspension stiffness (Table 5-2)", **STIFF),
        ParamSpec("K_w", 200000.0, "tyre stiffness (Table 5-2)", **STIFF),
        ParamSpec("C_w", 80.0, "tyre damping rate (Table 5-2)", unit="Ns/m", lo=0.0, hi=1e6),
        ParamSpec("road_roughness", 7e-8, "road model: Eq. 5-14 roughness C (Table 5-3 motorway; ISO 8608 class C: "
                  "2.56e-6 with waviness 2)", unit="m^3/cycle", lo=1e-12, hi=1e-2),
        ParamSpec("road_waviness", 2.5, "road model: Eq. 5-14 waviness w (Table 5-3 motorway; ISO 8608: 2)",
                  lo=1.0, hi=4.0),
        ParamSpec("speed", 70.0 * 0.44704, "road model: vehicle speed (Table 5-3 motorway: 70 mph)", unit="m/s",
                  lo=0.1, hi=100.0),
        ParamSpec("road_corner_hz", 3.0, "road model: corner of the Gauss-Markov road velocity", unit="Hz",
                  lo=0.01, hi=1000.0),
        ParamSpec("road_match_hz", 4.0, "road model: frequency at which its PSD equals the road's", unit="Hz",
                  lo=0.01, hi=100.0),
        ParamSpec("accel_noise_std", 25e-6 * G * np.sqrt(250.0), "accelerometer noise per sample (ADXL355: "
                  "25 ug/sqrt(Hz) band-limited to 250 Hz)", unit="m/s^2", lo=1e-7, hi=10.0),
        ParamSpec("travel_noise_std", 2e-5, "travel sensor noise per sample, its 12-bit quantisation over +-0.1 m "
                  "(LSB/sqrt(12) = 1.4e-5 m) included", unit="m", lo=1e-9, hi=0.01),
        ParamSpec("accel_bias_walk", 1e-4, "random-walk intensity of the accelerometer bias (its std grows as "
                  "walk * sqrt(t))", unit="m/s^2/sqrt(s)", lo=1e-9, hi=10.0),
        ParamSpec("travel_offset_walk", 1e-6, "random-walk intensity of the travel sensor offset",
                  unit="m/sqrt(s)", lo=1e-12, hi=0.1),
        ParamSpec("initial_travel_std", 1e-4, "initial std of the travel from static equilibrium (starts at rest)",
                  unit="m", lo=0.0, hi=1.0),
        ParamSpec("initial_velocity_std", 1e-3, "initial std of the body and wheel velocities (starts at rest; "
                  "give ~0.1 m/s for a start while driving)", unit="m/s", lo=0.0, hi=10.0),
        ParamSpec("initial_tyre_std", 0.01, "initial std of the tyre deflection", unit="m", lo=0.0, hi=1.0),
        ParamSpec("initial_bias_std", 0.5, "initial std of the accelerometer bias (estimate starts at 0)",
                  unit="m/s^2", lo=0.0, hi=100.0),
        ParamSpec("initial_offset_std", 2e-3, "initial std of the travel sensor offset (estimate starts at 0)",
                  unit="m", lo=0.0, hi=1.0),
        ParamSpec("start_s", 30.0, "time-varying (tabulated) gain for this long after reset, then the steady-state "
                  "gain", unit="s", lo=0.0, hi=3600.0),
        ParamSpec("force_uncertainty", 10.0, "std of the error of the known force as the model sees it, per step: "
                  "the damper force measurement's and the model's own (10 % of M_c or K is 10 % of the spring and "
                  "damper forces); process noise Gamma Gamma^T sigma^2 and accelerometer noise (sigma / M_c)^2",
                  unit="N", lo=0.0, hi=1e5),
        ParamSpec("accel_bandwidth_hz", 250.0, "the accelerometer's digital low-pass (first order, Tustin prewarped, "
                  "as the sensor block's accel_bandwidth_hz) that the filter models; at or above Nyquist 1/(2h): none",
                  unit="Hz", lo=1e-3, hi=1e9),
        ParamSpec("travel_bandwidth_hz", 200.0, "the travel sensor's digital low-pass (as the sensor block's "
                  "travel_bandwidth_hz); at or above Nyquist 1/(2h): none", unit="Hz", lo=1e-3, hi=1e9),
        *PLAUSIBILITY_PARAMS,
    )

    def _reset(self, params: dict, n: int) -> dict:
        self._reset_plausibility(params, n)
        values = np.stack([column(params[k], n) for k in DESIGN_PARAMS], axis=1)
        self._sets, which = np.unique(values, axis=0, return_inverse=True)
        self._which = np.ascontiguousarray(which.reshape(-1), dtype=np.int64)
        self._x = np.zeros((n, NX))  # prior estimate s-_k of the next step
        self._designs: dict[float, tuple[np.ndarray, ...]] = {}
        return self._rest(n)

    @property
    def state(self) -> dict:
        """The prior estimate of the next step, by state name (:data:`STATES`)."""
        return {name: self._x[:, i].copy() for i, name in enumerate(STATES)}

    def prepare(self, h: float) -> None:
        """Build the discrete filter and the gain table for ``h`` (the expensive part; cached)."""
        self._design(h)

    def _design(self, h: float) -> tuple[np.ndarray, ...]:
        """``(Phi, Gamma, H, D)`` per element ``(n, ...)``, ``K_inf`` ``(m, NX, 2)``, the gain table ``(m, L, NX, 2)``
        and the table length of each element ``(n,)`` for ``h`` (``m`` distinct parameter sets)."""
        if h not in self._designs:
            if not h > 0.0:
                raise ValueError(f"{self.NAME}: step h = {h!r} s; allowed: > 0")
            designs = kalman_designs(h, self._sets)
            steps = max(d[5].shape[0] for d in designs)
            table = np.zeros((len(designs), steps, NX, 2))
            for j, d in enumerate(designs):
                table[j, :d[5].shape[0]] = d[5]
            length = np.array([d[5].shape[0] for d in designs], dtype=np.int64)[self._which]
            w = self._which
            self._designs[h] = (
                *(np.ascontiguousarray(np.stack([d[i] for d in designs])[w]) for i in range(4)),
                np.ascontiguousarray(np.stack([d[4] for d in designs])), table, length)
        return self._designs[h]

    def _gain(self, h: float) -> np.ndarray:
        _, _, _, _, k_inf, table, length = self._design(h)
        gain = k_inf[self._which]
        if table.shape[1]:
            now = self._k < length
            if now.any():
                gain[now] = table[self._which[now], self._k[now]]
        return gain

    def _posterior(self, f, tr, force, h):
        phi, gam, hm, dm, *_ = self._design(h)
        y = np.stack([f - G, tr], axis=1)
        with np.errstate(invalid="ignore"):  # a non-finite input (a dropout) gives NaN, masked by the caller
            innovation = y - np.einsum("nij,nj->ni", hm, self._x) - dm * force[:, None]
            return self._x + np.einsum("nij,nj->ni", self._gain(h), innovation)

    def output(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        """The posterior estimates at t_k (0 for a faulted element); the state is unchanged."""
        f, tr, force = self._inputs(inputs)
        code, _, _ = self._check(f, (f, tr, force))
        post = self._posterior(f, tr, force, h)
        return self._masked(code, post[:, 1], post[:, 3], post[:, 1] - post[:, 3])

    def step(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        """Check the samples of t_k, then, where they are plausible, the measurement update and the prediction
        ``s-_{k+1} = Phi s+_k + Gamma F_k`` (the force held over the step)."""
        f, tr, force = self._inputs(inputs)
        code, run, sat = self._check(f, (f, tr, force))
        ok = code == OK
        if ok.any():
            phi, gam, *_ = self._design(h)
            post = self._posterior(f, tr, force, h)
            prior = np.einsum("nij,nj->ni", phi, post) + gam * force[:, None]
            self._x[ok] = prior[ok]
        self._commit(f, code, run, sat, h)
        return {}

    def _kernel_state(self, h: float) -> tuple:
        return (self._x, *self._plausibility_state(), *self._design(h), self._which)

    def kernel(self, h: float) -> kernels.Kernel:
        """The compiled :meth:`step` (:func:`_kalman_step_kernel`) on the block's arrays."""
        return kernels.Kernel(_kalman_step_kernel, self._kernel_state(h))

    def output_kernel(self, h: float) -> kernels.Kernel:
        """The compiled :meth:`output` (:func:`_kalman_output_kernel`), state unchanged."""
        return kernels.Kernel(_kalman_output_kernel, self._kernel_state(h))


@kernels.jitable
def kalman_posterior(i, x, k, hm, dm, k_inf, table, length, which, y0, y1, force, post):
    """The posterior of batch element ``i`` into ``post`` (NX,): ``x_i + K (y - H x_i - D F)`` (kernels only)."""
    w = which[i]
    gain = table[w, k[i]] if k[i] < length[i] else k_inf[w]
    r0 = y0 - dm[i, 0] * force
    r1 = y1 - dm[i, 1] * force
    for j in range(x.shape[1]):
        r0 -= hm[i, 0, j] * x[i, j]
        r1 -= hm[i, 1, j] * x[i, j]
    for j in range(x.shape[1]):
        post[j] = x[i, j] + (gain[j, 0] * r0 + gain[j, 1] * r1)


@kernels.kernel
def _kalman_output_kernel(state, inputs, outputs, h):
    """:meth:`QuarterCarKalman.output` per batch element (compiled by numba)."""
    (x, last, run, sat, fault, fault_step, fault_time, k, stuck_n, level, sat_n,
     phi, gam, hm, dm, k_inf, table, length, which) = state
    f_in, tr_in, force_in = inputs
    out_c, out_w, out_d, out_f = outputs
    post = np.empty(x.shape[1])
    for i in range(x.shape[0]):
        f, tr, force = f_in[i], tr_in[i], force_in[i]
        bad = not (np.isfinite(f) and np.isfinite(tr) and np.isfinite(force))
        code, _, _ = plausibility(f, bad, last[i], run[i], sat[i], fault[i], stuck_n[i], level[i], sat_n[i])
        out_f[i] = code
        if code != OK:
            out_c[i] = out_w[i] = out_d[i] = 0.0
            continue
        kalman_posterior(i, x, k, hm, dm, k_inf, table, length, which, f - G, tr, force, post)
        out_c[i] = post[1]
        out_w[i] = post[3]
        out_d[i] = post[1] - post[3]


@kernels.kernel
def _kalman_step_kernel(state, inputs, outputs, h):
    """:meth:`QuarterCarKalman.step` per batch element (compiled by numba)."""
    (x, last, run, sat, fault, fault_step, fault_time, k, stuck_n, level, sat_n,
     phi, gam, hm, dm, k_inf, table, length, which) = state
    f_in, tr_in, force_in = inputs
    nx = x.shape[1]
    post = np.empty(nx)
    for i in range(x.shape[0]):
        f, tr, force = f_in[i], tr_in[i], force_in[i]
        bad = not (np.isfinite(f) and np.isfinite(tr) and np.isfinite(force))
        code, r, s = plausibility(f, bad, last[i], run[i], sat[i], fault[i], stuck_n[i], level[i], sat_n[i])
        if code == OK:
            kalman_posterior(i, x, k, hm, dm, k_inf, table, length, which, f - G, tr, force, post)
            for a in range(nx):
                acc = gam[i, a] * force
                for b in range(nx):
                    acc += phi[i, a, b] * post[b]
                x[i, a] = acc
        elif fault[i] == OK:
            fault_step[i] = k[i]
            fault_time[i] = k[i] * h
        fault[i] = code
        last[i] = f
        run[i] = r
        sat[i] = s
        k[i] += 1
