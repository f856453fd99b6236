"""The sensors of a semi-active suspension ECU: a body accelerometer and a suspension travel sensor.

:class:`SensorSuite` turns the plant's true body acceleration (m/s^2, heave up positive) and suspension travel
(m) into what the ECU reads: ``sensors/body_imu`` (the accelerometer's specific force, REP 145: a sensor at
rest reads +g) and ``sensors/suspension_travel``.  Both outputs are direct-feedthrough (DESIGN 4): sample k
comes from input k through the sensor's discrete chain; :meth:`SensorSuite.output` computes it from the state
at t_k without changing it, :meth:`SensorSuite.step` commits the state for step k + 1.

The chain of a channel, per step k of length h (accelerometer; the travel sensor is the same without g)::

    f_k = a_k + g                                     specific force, g = 9.80665 m/s^2
    b_k = offset + r_k,  r_{k+1} = r_k + drift sqrt(h) n1_k          bias: offset plus a random walk
    u_k = f_k + b_k + sigma n0_k,  sigma = noise_density sqrt(1 / (2 h))  white noise to Nyquist, one-sided
    y_k = c0 (u_k + u_{k-1}) + p y_{k-1}              first-order low-pass of bandwidth fc
    out_k = LSB round(clip(y_k, -range, range) / LSB) saturation, then quantisation to the LSB

with ``n0_k``, ``n1_k`` standard normals of :func:`mr_estimation.noise.normal` (counters: the seed, the stream,
the batch element, the step k; streams 0 accelerometer noise, 1 accelerometer drift, 2 travel noise, 3 travel
drift).  The noise and the bias enter *before* the filter: they model the sensing element and its analogue
front end, whose output the converter's digital filter band-limits, so the output noise has the one-sided
density ``noise_density |H(f)|`` (``noise_density`` in the pass band) and the per-sample variance
``sigma^2 K / (1 + K)`` (:meth:`SensorSuite.output_noise_std`).  A density over the full band to Nyquist,
``sigma^2 = density^2 / (2 h)``, is what a sampled white noise of that density has.

The filter is the bilinear (Tustin) transform of ``1 / (1 + s / (2 pi fc))`` prewarped at fc:
``K = tan(pi fc h)``, ``c0 = K / (1 + K)``, ``p = (1 - K) / (1 + K)``, so that ``bandwidth_hz`` is the
-3 dB and -45 degree point at any step (the step-invariant form ``y += (1 - exp(-2 pi fc h)) (u - y)``
gives -2.2 dB and -12 degrees at 250 Hz with h = 1 ms, where ``2 pi fc h = pi / 2``); its zero at Nyquist
suppresses the noise there, as a converter's decimation filter does.  At fc = 1 / (4 h) (the ADXL355's
ODR / 4 at h = 1 / ODR) it is the two-tap mean ``(u_k + u_{k-1}) / 2``.  A bandwidth at or above the Nyquist
frequency ``1 / (2 h)`` means no filter (``y_k = u_k``: the sample is the sensor's own band limit).  The filter
starts at the steady state of input 0 (``u = y = g + offset``, the travel ``offset``), so there is no start-up
transient.  ``resolution`` 0 means no quantisation.  The filter coefficients (``numpy.tan``) and the noise
scales (``numpy.sqrt``) are computed once per step length in numpy and shared with the kernels, and the noise
itself is computed from exactly rounded operations (:mod:`mr_estimation.noise`), so the numpy path and the
compiled kernels agree bit for bit (test_sensors.py).

Accelerometer faults (``accel_fault``, from ``accel_fault_at`` s on: the first step k with ``k h >= accel_fault_at``,
the block counting its steps from the reset):

* ``stuck``: a frozen output register: the output holds the last sample delivered before the onset (sample
  k_on - 1; with the onset at t0, the reading at rest without noise);
* ``saturated``: the output pinned at ``+accel_range`` (a hit, or an electrical fault at the rail);
* ``dropout``: the digital interface returns zeros from the onset on (a disconnected or shorted data line reads
  0x00000: a specific force of exactly 0, free fall, which no car on its wheels shows for long).  A non-finite
  value is never output: the graph's nodes would not carry it (DESIGN 7), so offline and graph runs agree.

Defaults.  The accelerometer is the Analog Devices ADXL355 (low-noise 3-axis MEMS), with the figures as they
are quoted for the EVAL-ADXL355-PMDZ board and in common drivers; they were *not* checked against the data sheet
itself (no access here):

* noise density 25 ug/sqrt(Hz) (the Z axis; X/Y are quoted lower, 22.5 ug/sqrt(Hz));
* range +-2.048 g with 20-bit output, 256000 LSB/g: LSB = 3.9 ug (g / 256000 = 3.8307e-5 m/s^2), and the
  range exactly 2^19 LSB;
* bandwidth 250 Hz: output data rate 1 kHz, the digital low-pass corner at ODR / 4;
* zero-g offset 25 mg: the data sheet's bound on the zero-g offset, used as a typical installed bias;
* bias drift 10 ug/sqrt(s): an *assumption* (a bias random walk of 0.6 mg over an hour, the order of the
  ADXL355's quoted offset temperature coefficient, about 0.15 mg/degC, over a few degrees); not a data-sheet
  figure.

The travel sensor is an *assumed* linear potentiometer (or LVDT) over +-0.1 m read by a 12-bit converter over
the range (LSB 0.2 m / 4096 = 48.8 um), noise 1 um/sqrt(Hz) (about a third of an LSB rms over its bandwidth),
bandwidth 200 Hz (its anti-aliasing filter), offset 0.5 mm (the installation's zero error), no drift; all
assumptions, not a product's data.  Every value is SI in the parameters (g = 9.80665 m/s^2).

Kernels.  :meth:`SensorSuite.output_kernel` and :meth:`SensorSuite.kernel` are the compiled twins of
:meth:`SensorSuite.output` and :meth:`SensorSuite.step` on the same state arrays (the numpy path continues where
a compiled run stopped).  They call :func:`mr_estimation.noise.normal_scalar`, defined in another file, so they
close over :data:`mr_estimation.noise.SOURCE_DIGEST`, which numba's cache index hashes: an edit of noise.py
recompiles them (numba's on-disk cache is otherwise keyed on this file only, :func:`mr_core.kernels.jitable`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from mr_core import kernels
from mr_core.block import Block, ParameterError, ParamSpec, column
from mr_estimation import noise

#: Standard gravity (m/s^2): an accelerometer at rest reads +G0 upward (REP 145).
G0 = 9.80665
#: ADXL355 sensitivity at +-2.048 g (as quoted, not checked against the data sheet): 256000 LSB/g.
ADXL355_LSB = G0 / 256000.0
#: The accelerometer faults (``accel_fault``), by code (the index).
FAULTS = ("none", "stuck", "saturated", "dropout")
#: Noise streams of :func:`mr_estimation.noise.normal`.
STREAM_ACCEL_NOISE, STREAM_ACCEL_DRIFT, STREAM_TRAVEL_NOISE, STREAM_TRAVEL_DRIFT = 0, 1, 2, 3

_ADXL = "ADXL355 as quoted for the EVAL-ADXL355-PMDZ and drivers, not checked against the data sheet"
_POT = "assumed linear potentiometer, not a product's data"
_STREAMS_WHITE = np.array([[STREAM_ACCEL_NOISE], [STREAM_TRAVEL_NOISE]], dtype=np.uint64)
_STREAMS_DRIFT = np.array([[STREAM_ACCEL_DRIFT], [STREAM_TRAVEL_DRIFT]], dtype=np.uint64)


def _channel_params(prefix: str, what: str, unit: str, density, drift, offset, bandwidth, rng, lsb, source: str,
                    offset_limit: float, range_limit: tuple[float, float], lsb_limit: float) -> tuple[ParamSpec, ...]:
    return (
        ParamSpec(f"{prefix}_noise_density", density, f"{what} white noise density, one-sided, entering before the "
                  f"filter ({source})", f"{unit}/sqrt(Hz)", 0.0, 1.0),
        ParamSpec(f"{prefix}_drift", drift, f"{what} bias random walk: b_k+1 = b_k + drift sqrt(h) n_k "
                  f"({'assumed' if prefix == 'accel' else source})", f"{unit}/sqrt(s)", 0.0, 1.0),
        ParamSpec(f"{prefix}_offset", offset, f"{what} constant bias (offset) ({source})", unit,
                  -offset_limit, offset_limit),
        ParamSpec(f"{prefix}_bandwidth_hz", bandwidth, f"{what} first-order low-pass -3 dB bandwidth (Tustin, "
                  f"prewarped); at or above the Nyquist frequency 1/(2h): no filter ({source})", "Hz", 1e-3, 1e9),
        ParamSpec(f"{prefix}_range", rng, f"{what} full scale: the output saturates at +-range ({source})", unit,
                  *range_limit),
        ParamSpec(f"{prefix}_resolution", lsb, f"{what} LSB: the output is rounded to a multiple of it; 0: no "
                  f"quantisation ({source})", unit, 0.0, lsb_limit),
    )


class _Channel(dict):
    """One sensor's state and constants: own contiguous ``(n,)`` float arrays by name (:attr:`FIELDS`), shared with
    the kernels.  A dict (read as attributes too), so that whatever walks a block's arrays (a checkpoint, the kernel
    contract test) finds them."""

    FIELDS = ("u", "y", "r", "off", "sigma", "walk", "c0", "c1", "p", "rng", "res")

    def __getattr__(self, name: str) -> np.ndarray:
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None

    __setattr__ = dict.__setitem__

    def __init__(self, n: int, offset, rng, res, rest_input: float) -> None:
        self.off, self.rng, self.res = column(offset, n), column(rng, n), column(res, n)
        self.r = np.zeros(n)                       # random-walk part of the bias
        self.u = (rest_input + self.off) + 0.0     # filter input and output at t_{k-1}: steady at rest
        self.y = self.u.copy()
        self.sigma, self.walk, self.c0, self.c1, self.p = (np.zeros(n) for _ in range(5))

    def arrays(self) -> tuple:
        """The arrays in :attr:`FIELDS` order (the kernels' channel tuple)."""
        return tuple(self[name] for name in self.FIELDS)

    def prepare(self, h: float, density, drift, bandwidth) -> None:
        """The noise scales and filter coefficients of the step ``h`` (s), written in place."""
        self.sigma[...] = density * np.sqrt(0.5 / h)
        self.walk[...] = drift * np.sqrt(h)
        fc = np.broadcast_to(np.asarray(bandwidth, dtype=float), self.c0.shape)
        filtered = fc * h < 0.5
        big_k = np.tan(np.pi * np.where(filtered, fc, 0.0) * h)
        self.c0[...] = np.where(filtered, big_k / (1.0 + big_k), 1.0)
        self.c1[...] = np.where(filtered, self.c0, 0.0)
        self.p[...] = np.where(filtered, (1.0 - big_k) / (1.0 + big_k), 0.0)

    def variance_gain(self) -> np.ndarray:
        """Output variance / input variance of the filter for white input: ``K / (1 + K) = c0`` (1 unfiltered)."""
        return self.c0.copy()


class SensorSuite(Block):
    """Body accelerometer and suspension travel sensor of a semi-active suspension ECU (module docstring).

    Inputs ``plant/body_acceleration`` (m/s^2) and ``plant/suspension_travel`` (m); outputs ``sensors/body_imu``
    (specific force, m/s^2, +g at rest) and ``sensors/suspension_travel`` (m), both direct-feedthrough.
    """

    NAME = "sensors"
    INPUTS = ("plant/body_acceleration", "plant/suspension_travel")
    OUTPUTS = ("sensors/body_imu", "sensors/suspension_travel")
    FEEDTHROUGH = OUTPUTS
    DEPENDS = {"sensors/body_imu": ("plant/body_acceleration",),
               "sensors/suspension_travel": ("plant/suspension_travel",)}
    PARAMS = (
        *_channel_params("accel", "accelerometer", "m/s^2", 25e-6 * G0, 10e-6 * G0, 25e-3 * G0, 250.0,
                         2**19 * ADXL355_LSB, ADXL355_LSB, _ADXL, 100.0, (1e-3, 1e4), 10.0),
        ParamSpec("accel_fault", "none", "accelerometer fault from accel_fault_at on: stuck (the output holds the "
                  "last sample before the onset), saturated (pinned at +accel_range), dropout (the interface reads "
                  "zeros: exactly 0)", kind="str", choices=FAULTS, batchable=False),
        ParamSpec("accel_fault_at", 0.0, "time from the run start (t = k h, the block counting its steps) at which "
                  "the accelerometer fault begins", "s", 0.0, 1e9),
        *_channel_params("travel", "suspension travel sensor", "m", 1e-6, 0.0, 5e-4, 200.0, 0.1, 0.2 / 4096, _POT,
                         1.0, (1e-4, 10.0), 1.0),
        ParamSpec("seed", 0, "noise seed (mr_estimation.noise counters: seed, stream, batch element, step)",
                  kind="int", lo=0, hi=2**32 - 1),
    )

    def _reset(self, params: dict, n: int) -> dict:
        for prefix in ("accel", "travel"):
            if np.any(np.asarray(params[f"{prefix}_resolution"]) > np.asarray(params[f"{prefix}_range"])):
                raise ParameterError(f"{self.NAME}: parameter '{prefix}_resolution' = "
                                     f"{params[f'{prefix}_resolution']!r} is invalid; allowed: at most "
                                     f"{prefix}_range = {params[f'{prefix}_range']!r}")
        self._p = params
        self._accel = _Channel(n, params["accel_offset"], params["accel_range"], params["accel_resolution"], G0)
        self._travel = _Channel(n, params["travel_offset"], params["travel_range"], params["travel_resolution"], 0.0)
        self._k = np.zeros(1, dtype=np.int64)      # steps taken since the reset: the noise counter
        self._seed = column(params["seed"], n).astype(np.uint64)
        self._index = np.arange(n, dtype=np.uint64)
        self._mode = np.array([float(FAULTS.index(params["accel_fault"]))])
        self._k_on = np.full(n, np.inf)            # first faulty step (set per step length)
        self._h = None
        self._white_k, self._white = -1, None      # the white noise of step _white_k (a pure function of k)
        rest = [_chain(c.u, 0.0, 0.0, 0.0, c.u, c.u, 1.0, 0.0, 0.0, c.rng, c.res)[2]  # at rest, no noise
                for c in (self._accel, self._travel)]
        self._held = np.array(rest[0])             # the accelerometer's last good sample (stuck fault)
        onset = column(params["accel_fault_at"], n) <= 0.0
        imu = _fault(rest[0], onset, self._mode[0], self._held, self._accel.rng)
        return {"sensors/body_imu": np.array(imu), "sensors/suspension_travel": np.array(rest[1])}

    def prepare(self, h: float) -> None:
        """The noise scales, filter coefficients and fault onset step of the step ``h`` (s), once per ``h``."""
        if h == self._h:
            return
        if not h > 0.0:
            raise ValueError(f"{self.NAME}: step length h = {h!r} s must be > 0")
        p = self._p
        for c, prefix in ((self._accel, "accel"), (self._travel, "travel")):
            c.prepare(h, p[f"{prefix}_noise_density"], p[f"{prefix}_drift"], p[f"{prefix}_bandwidth_hz"])
        at = column(p["accel_fault_at"], self.n)
        self._k_on[...] = np.inf if p["accel_fault"] == "none" else np.maximum(np.ceil(at / h - 1e-9), 0.0)
        self._h = h

    def noise_std(self, h: float) -> dict[str, np.ndarray]:
        """Per topic, the white noise std per sample before the filter, ``density sqrt(1 / (2 h))`` (``(n,)``)."""
        self.prepare(h)
        return {"sensors/body_imu": self._accel.sigma.copy(), "sensors/suspension_travel": self._travel.sigma.copy()}

    def output_noise_std(self, h: float) -> dict[str, np.ndarray]:
        """Per topic, the std per sample of the filtered white noise (before quantisation), ``sigma sqrt(K/(1+K))``."""
        self.prepare(h)
        return {t: c.sigma * np.sqrt(c.variance_gain())
                for t, c in zip(self.OUTPUTS, (self._accel, self._travel))}

    def frequency_response(self, f, h: float) -> dict[str, np.ndarray]:
        """Per topic, the filter's complex gain ``H(exp(j 2 pi f h))`` at the frequencies ``f`` (Hz), shape
        ``(n, f.size)``."""
        self.prepare(h)
        z1 = np.exp(-2j * np.pi * np.asarray(f, dtype=float).reshape(1, -1) * h)
        out = {}
        for t, c in zip(self.OUTPUTS, (self._accel, self._travel)):
            out[t] = (c.c0[:, None] + c.c1[:, None] * z1) / (1.0 - c.p[:, None] * z1)
        return out

    def _noise(self, streams: np.ndarray, k: int) -> np.ndarray:
        """Standard normals of ``streams`` (``(2, 1)``) at step ``k``, ``(2, n)``."""
        return noise.normal_u64(self._seed[None, :], streams, self._index[None, :], np.uint64(k))

    def _chains(self, inputs: Mapping[str, np.ndarray]) -> tuple:
        """``(u, y, q)`` of both channels at the current step (state unchanged)."""
        k = int(self._k[0])
        a, t = self._accel, self._travel
        if self._white_k != k:
            self._white = self._noise(_STREAMS_WHITE, k) if np.any(a.sigma) or np.any(t.sigma) else np.zeros(2)
            self._white_k = k
        z = self._white
        f = inputs["plant/body_acceleration"] + G0
        acc = _chain(f, a.off + a.r, a.sigma, z[0], a.u, a.y, a.c0, a.c1, a.p, a.rng, a.res)
        trav = _chain(inputs["plant/suspension_travel"], t.off + t.r, t.sigma, z[1], t.u, t.y, t.c0, t.c1, t.p, t.rng,
                      t.res)
        return acc, trav

    def output(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        """The readings of step k from input k and the state at t_k (module docstring); the state is unchanged."""
        self.prepare(h)
        (_, _, qa), (_, _, qt) = self._chains(inputs)
        active = self._k[0] >= self._k_on
        imu = _fault(qa, active, self._mode[0], self._held, self._accel.rng)
        return {"sensors/body_imu": np.array(imu, dtype=float), "sensors/suspension_travel": np.array(qt, dtype=float)}

    def step(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        """Commit the filter states, the register of the last good sample and the bias random walks of step k;
        advance the step counter.  No sampled outputs."""
        self.prepare(h)
        k = int(self._k[0])
        a, t = self._accel, self._travel
        (ua, ya, qa), (ut, yt, _) = self._chains(inputs)
        self._held[...] = kernels.where(k >= self._k_on, self._held, qa)
        a.u[...], a.y[...], t.u[...], t.y[...] = ua, ya, ut, yt
        if np.any(a.walk) or np.any(t.walk):
            d = self._noise(_STREAMS_DRIFT, k)
            a.r[...] = a.r + a.walk * d[0]
            t.r[...] = t.r + t.walk * d[1]
        self._k[0] = k + 1
        return {}

    def _state(self, h: float) -> tuple:
        self.prepare(h)
        return (self._k, self._seed, self._held, self._k_on, self._mode, self._accel.arrays(), self._travel.arrays())

    def output_kernel(self, h: float) -> kernels.Kernel:
        """The compiled :meth:`output` (:func:`_output_kernel`) on this block's state arrays."""
        return kernels.Kernel(_output_kernel, self._state(h))

    def kernel(self, h: float) -> kernels.Kernel:
        """The compiled :meth:`step` (:func:`_step_kernel`) on this block's state arrays."""
        return kernels.Kernel(_step_kernel, self._state(h))


@kernels.jitable
def _chain(x, bias, sigma, z, u_prev, y_prev, c0, c1, p, rng, res):
    """One channel at step k: the filter input ``u`` (signal, bias and white noise ``sigma z``), the filter output
    ``y`` and the reading ``q`` (saturated, quantised to ``res`` unless 0)."""
    u = (x + bias) + sigma * z
    y = c0 * u + c1 * u_prev + p * y_prev
    y_sat = np.minimum(np.maximum(y, -rng), rng)
    quantise = res > 0.0
    lsb = kernels.where(quantise, res, 1.0)
    return u, y, kernels.where(quantise, np.floor(y_sat / lsb + 0.5) * lsb, y_sat)


@kernels.jitable
def _fault(q, active, mode, held, rng):
    """The accelerometer reading with its fault ``mode`` (index in :data:`FAULTS`) where ``active``."""
    out = kernels.where(mode == 3.0, 0.0, kernels.where(mode == 2.0, rng, kernels.where(mode == 1.0, held, q)))
    return kernels.where(active, out, q)


@kernels.jitable
def _channel_at(chan, i, x, z):
    """:func:`_chain` of batch element ``i`` of a channel's arrays (:attr:`_Channel.FIELDS`), in a kernel."""
    u, y, r, off, sigma, walk, c0, c1, p, rng, res = chan
    return _chain(x, off[i] + r[i], sigma[i], z, u[i], y[i], c0[i], c1[i], p[i], rng[i], res[i])


def _kernels(noise_source: str) -> tuple:
    """The output and step kernels, closing over ``noise_source`` (:data:`mr_estimation.noise.SOURCE_DIGEST`):
    numba's cache index hashes a closure's cell contents, so an edit of noise.py, whose
    :func:`~mr_estimation.noise.normal_scalar` they call, recompiles them (module docstring, "Kernels")."""

    def _output_kernel(state, inputs, outputs, h):
        """:meth:`SensorSuite.output` per batch element (compiled by numba)."""
        _ = noise_source
        counter, seed, held, k_on, mode, acc, trav = state
        accel, travel = inputs
        imu, meas = outputs
        k = counter[0]
        for i in range(seed.size):
            qa = _channel_at(acc, i, accel[i] + G0, noise.normal_scalar(seed[i], 0, i, k))[2]
            imu[i] = _fault(qa, k >= k_on[i], mode[0], held[i], acc[9][i])
            meas[i] = _channel_at(trav, i, travel[i], noise.normal_scalar(seed[i], 2, i, k))[2]

    def _step_kernel(state, inputs, outputs, h):
        """:meth:`SensorSuite.step` per batch element (compiled by numba)."""
        _ = noise_source
        counter, seed, held, k_on, mode, acc, trav = state
        accel, travel = inputs
        k = counter[0]
        for i in range(seed.size):
            ua, ya, qa = _channel_at(acc, i, accel[i] + G0, noise.normal_scalar(seed[i], 0, i, k))
            ut, yt, _q = _channel_at(trav, i, travel[i], noise.normal_scalar(seed[i], 2, i, k))
            if not k >= k_on[i]:
                held[i] = qa
            acc[0][i], acc[1][i], trav[0][i], trav[1][i] = ua, ya, ut, yt
            acc[2][i] = acc[2][i] + acc[5][i] * noise.normal_scalar(seed[i], 1, i, k)   # r += walk n1
            trav[2][i] = trav[2][i] + trav[5][i] * noise.normal_scalar(seed[i], 3, i, k)
        counter[0] = k + 1

    return kernels.kernel(_output_kernel), kernels.kernel(_step_kernel)


_output_kernel, _step_kernel = _kernels(noise.SOURCE_DIGEST)
