"""The servo-hydraulic damper test rig of thesis Secs. 6.2-6.3, as a batched numpy model.

The rig imposes a displacement on the damper specimen and measures the force it takes
(Fig. 6-1).  Its parts, each a parameter:

* **Displacement control loop** (Instron controller, Moog D765 servo-valves, actuator): a
  second-order low-pass from the demanded to the actual displacement whose -3 dB frequency is
  the rated bandwidth ``rig.bandwidth_hz`` = 40 Hz (Sec. 6.2)::

      x_a'' = w_n^2 (x_d(t - tau_t) - x_a) - 2 zeta w_n x_a'
      w_3dB / w_n = sqrt(1 - 2 zeta^2 + sqrt(4 zeta^4 - 4 zeta^2 + 2))

  with ``rig.damping_ratio`` zeta = 0.707 and a transport delay ``rig.transport_delay_s``
  tau_t (controller and converter latency).  Its phase is close to a pure delay, the low
  frequency group delay ``2 zeta / w_n + tau_t`` (5.6 ms at 40 Hz), and with the half-step
  delay of the sampled (zero-order-held) demand this is the "approximately 6 ms" effective
  delay the thesis identifies from the phase, dt = -phi / (360 f) (Fig. 6-5, Sec. 6.3.1).
* **Limits**: the servo-valve flow limits the actuator velocity to ``rig.velocity_m_s``
  (+/-1 m/s), the end stops the stroke to ``rig.stroke_m`` (+/-50 mm), and the actuator and
  load cell carry ``rig.force_n`` (+/-25 kN).  Each saturation sets a status flag.
* **Current amplifier** (Kepco BOP in current mode): a first-order lag of bandwidth
  ``rig.amp_bandwidth_hz`` = 13 kHz (27 us rise time), output limited to +/-``rig.amp_current_a``
  = 6 A (Sec. 6.2).
* **Specimen**: a damper block (the MR damper model of Sec. 5.2) driven by the actual motion
  and the amplifier's current; **load cell**: its force plus optional Gaussian noise
  ``rig.noise_n`` (seeded by ``rig.seed``).

The demand is held over the exchange step as a D/A converter holds it; delayed by tau_t it is
piecewise constant with one break inside the step, so the linear loop is advanced exactly (the
matrix exponential over each piece).  Where the motion comes within half of a velocity or
stroke limit, the step is redone in ``rig.substeps`` exact substeps, each followed by the
saturations.

:class:`RigStation` is the rig seen through its converters (:mod:`hils_bridge.calibration`):
channel values in and out.  The in-process ``sim`` backend and the ``udp_rig_sim`` target both
step a station, so the two paths compute the same numbers.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from hils_bridge.calibration import Calibration
from hils_bridge.identification import effective_delay_s, natural_frequency_rad_s
from hils_bridge.protocol import Status
from mr_core import kernels
from mr_core.block import Block, ParamSpec, as_batch, clip

RIG_PARAMS = (
    ParamSpec("rig.bandwidth_hz", 40.0, "displacement loop -3 dB bandwidth (Sec. 6.2)", unit="Hz", lo=1.0,
              hi=1000.0, batchable=False),
    ParamSpec("rig.damping_ratio", 0.707, "displacement loop damping ratio", lo=0.3, hi=3.0, batchable=False),
    ParamSpec("rig.transport_delay_s", 0.0, "controller and converter latency before the loop", unit="s",
              lo=0.0, hi=0.05, batchable=False),
    ParamSpec("rig.substeps", 10, "loop integration substeps per exchange step", kind="int", lo=1, hi=1000,
              batchable=False),
    ParamSpec("rig.stroke_m", 0.05, "actuator end stops, +/-", unit="m", lo=1e-3, hi=1.0, batchable=False),
    ParamSpec("rig.velocity_m_s", 1.0, "servo-valve velocity limit, +/-", unit="m/s", lo=1e-3, hi=20.0,
              batchable=False),
    ParamSpec("rig.force_n", 25000.0, "actuator and load-cell capacity, +/-", unit="N", lo=1.0, hi=1e7,
              batchable=False),
    ParamSpec("rig.amp_bandwidth_hz", 13000.0, "current amplifier bandwidth (Kepco BOP, Sec. 6.2)", unit="Hz",
              lo=1.0, hi=1e6, batchable=False),
    ParamSpec("rig.amp_current_a", 6.0, "current amplifier output limit, +/-", unit="A", lo=0.01, hi=100.0,
              batchable=False),
    ParamSpec("rig.failsafe_current_a", 0.0, "current the rig applies in its safe state", unit="A", lo=0.0,
              hi=100.0, batchable=False),
    ParamSpec("rig.noise_n", 0.0, "load-cell noise standard deviation", unit="N", lo=0.0, hi=1e4,
              batchable=False),
    ParamSpec("rig.seed", 0, "load-cell noise seed", kind="int", lo=0, hi=2**31 - 1, batchable=False),
)

#: Status bits as uint32 scalars (a bool mask times a bit is the flag word; no enum look-ups per step).
_FLAG = {flag: np.uint32(flag) for flag in Status}

SPECIMEN_INPUTS = ("damper/displacement", "damper/velocity", "damper/current_cmd")


def effective_delay(params: dict, h: float) -> float:
    """Low-frequency delay [s] from demand sample to measured sample: 2 zeta / w_n + tau_t + h / 2."""
    return effective_delay_s(params["rig.bandwidth_hz"], params["rig.damping_ratio"], params["rig.transport_delay_s"],
                             h)


class ServoHydraulicRig:
    """The rig in SI units, batched over ``n`` specimens (all with the same rig parameters)."""

    def __init__(self, params: dict, specimen: Block) -> None:
        self.p = params
        self.specimen = specimen

    def reset(self, specimen_params: dict, n: int) -> dict:
        """Actuator at rest at 0, amplifier off; returns the measurement at t0."""
        self.n = n
        self.x = np.zeros(n)
        self.v = np.zeros(n)
        self.i = np.zeros(n)
        self._rng = np.random.default_rng(self.p["rig.seed"])
        force = self.specimen.reset(specimen_params, n)["damper/force"]
        self._kernel, self._h = None, None  # the next step discretises and prepares the kernel on the new state
        return self._measure(np.broadcast_to(force, (n,)), np.zeros(n, dtype=np.uint32))

    def _discretise(self, h: float) -> None:
        p = self.p
        wn = natural_frequency_rad_s(p["rig.bandwidth_hz"], p["rig.damping_ratio"])
        aug = np.zeros((3, 3))
        aug[:2, :2] = [[0.0, 1.0], [-wn**2, -2.0 * p["rig.damping_ratio"] * wn]]
        aug[1, 2] = wn**2

        def exact(dt):  # state transition and input gain of the loop over dt with the input held
            e = expm(aug * dt)
            return e[:2, :2], e[:2, 2]

        m, r = divmod(p["rig.transport_delay_s"], h)
        self._m, self._r = int(m), r
        self._pieces = [exact(r), exact(h - r)] if r > 1e-15 else [exact(h)]
        self._sub = exact(h / p["rig.substeps"])
        self._hist = np.zeros((self._m + 2, self.n))  # demands of steps k-m-1 .. k
        self._h = h
        self.prepare(h)

    def step(self, x_demand: np.ndarray, i_demand: np.ndarray, h: float) -> dict:
        """Hold the demands over [t, t + h]; return the measurement at t + h (SI) and status flags."""
        if getattr(self, "_h", None) != h:
            self._discretise(h)
        p = self.p
        self._hist[:-1] = self._hist[1:]
        self._hist[-1] = x_demand
        # the delayed demand: x_d[k-m-1] for the first r of the step, then x_d[k-m]
        inputs = [self._hist[0], self._hist[1]] if len(self._pieces) == 2 else [self._hist[1]]
        x0, v0 = self.x, self.v
        x, v = x0, v0
        for (phi, gamma), u in zip(self._pieces, inputs):
            x, v = phi[0, 0] * x + phi[0, 1] * v + gamma[0] * u, phi[1, 0] * x + phi[1, 1] * v + gamma[1] * u
        vmax, stroke = p["rig.velocity_m_s"], p["rig.stroke_m"]
        status = np.zeros(self.n, dtype=np.uint32)
        if (np.abs(v) > 0.5 * vmax).any() or (np.abs(x) > 0.5 * stroke).any():
            x, v, status = self._saturating(x0, v0, inputs, h)  # near a limit: substeps with the saturations
        self.x, self.v = x, v
        amp_max = p["rig.amp_current_a"]
        i_cmd = clip(i_demand, -amp_max, amp_max)
        status |= (i_cmd != i_demand) * _FLAG[Status.CURRENT_LIMIT]
        tau = 1.0 / (2.0 * math.pi * p["rig.amp_bandwidth_hz"])
        decay = math.exp(-h / tau)
        i_mean = i_cmd + (self.i - i_cmd) * tau / h * (1.0 - decay)  # mean of the exact lag over the step
        self.i = i_cmd + (self.i - i_cmd) * decay
        force = self._specimen_step(x0, (self.x - x0) / h, i_mean, h)
        return self._measure(as_batch(force, self.n), status)

    def _specimen_step(self, x, v, i, h) -> np.ndarray:
        """The specimen's force at the end of the step, as the load cell sees it: the specimen (a direct-
        feedthrough damper) advanced over the step at the mean velocity ``v``, then its force at the end
        position ``x + v h``.  Through its compiled kernels where it has them (the same equations, to rounding;
        compiled with the step's discretisation, :meth:`prepare`), else its numpy step and output."""
        if self._kernel is not None and self._kernel[0] == h:
            _, step_fn, out_fn, state, out_state, ins, out = self._kernel
            ins[0][:], ins[1][:], ins[2][:] = x, v, i
            step_fn(state, ins, (), h)
            ins[0][:] = x + v * h
            out_fn(out_state, ins, out, h)
            return out[0]
        inputs = {"damper/displacement": x, "damper/velocity": v, "damper/current_cmd": i}
        self.specimen.step(inputs, h)
        return self.specimen.output({**inputs, "damper/displacement": x + v * h}, h)["damper/force"]

    def prepare(self, h: float) -> None:
        """Compile (or load) the specimen's kernel for the step ``h`` now, before the run (never on its path)."""
        self._kernel = None
        if not kernels.ENABLED:
            return
        out_kernel, kernel = self.specimen.output_kernel(h), self.specimen.kernel(h)
        if kernel is None or out_kernel is None or tuple(self.specimen.INPUTS) != SPECIMEN_INPUTS:
            return
        ins = tuple(np.zeros(self.n) for _ in SPECIMEN_INPUTS)
        out = (np.zeros(self.n),)
        saved = [(a, a.copy()) for a in kernel.state if a.flags.writeable]
        kernel.fn.compiled(kernel.state, ins, (), h)
        out_kernel.fn.compiled(out_kernel.state, ins, out, h)
        for a, copy in saved:
            a[...] = copy
        self._kernel = (h, kernel.fn.compiled, out_kernel.fn.compiled, kernel.state, out_kernel.state, ins, out)

    def _saturating(self, x, v, inputs, h):
        """The step in ``rig.substeps`` exact substeps, each followed by the velocity and stroke limits."""
        p = self.p
        (phi, gamma), dt = self._sub, h / p["rig.substeps"]
        vmax, stroke = p["rig.velocity_m_s"], p["rig.stroke_m"]
        status = np.zeros(self.n, dtype=np.uint32)
        for j in range(p["rig.substeps"]):
            u = inputs[0] if len(inputs) == 2 and j * dt < self._r else inputs[-1]
            start = x
            x, v = phi[0, 0] * x + phi[0, 1] * v + gamma[0] * u, phi[1, 0] * x + phi[1, 1] * v + gamma[1] * u
            fast = np.abs(v) > vmax
            v = np.clip(v, -vmax, vmax)
            x = np.clip(x, start - vmax * dt, start + vmax * dt)  # the valve's flow limits the travel too
            stop = np.abs(x) > stroke
            x = np.clip(x, -stroke, stroke)
            v = np.where(stop & (x * v > 0), 0.0, v)
            status |= fast * _FLAG[Status.VELOCITY_LIMIT]
            status |= stop * _FLAG[Status.STROKE_LIMIT]
        return x, v, status

    def _measure(self, force: np.ndarray, status: np.ndarray) -> dict:
        cap = self.p["rig.force_n"]
        if self.p["rig.noise_n"] > 0.0:
            force = force + self._rng.normal(0.0, self.p["rig.noise_n"], self.n)
        status = status | (np.abs(force) > cap) * _FLAG[Status.FORCE_LIMIT]
        return {"displacement": self.x.copy(), "force": clip(force, -cap, cap), "current": self.i.copy(),
                "status": status}


class RigStation:
    """The rig behind its converters: demands and measurements in channel units (V or counts).

    It also keeps the rig's own safety state: a demand flagged SAFE (or ESTOP, which latches)
    makes the rig hold the actuator where it is and apply ``rig.failsafe_current_a``.
    """

    def __init__(self, calibration: Calibration, params: dict, specimen: Block) -> None:
        self.cal = calibration
        self.rig = ServoHydraulicRig(params, specimen)
        self.failsafe = params["rig.failsafe_current_a"]

    def reset(self, specimen_params: dict, n: int) -> dict:
        self.estop = False
        self.hold = None
        return self._channels(self.rig.reset(specimen_params, n), np.zeros(n, dtype=np.uint32))

    def step(self, x_raw, i_raw, h: float, safe: bool = False, estop: bool = False) -> dict:
        """One exchange: channel demands in, channel measurements and status flags out."""
        self.estop = self.estop or estop
        x_d = self.cal["displacement_demand"].to_si(x_raw)
        i_d = self.cal["current_demand"].to_si(i_raw)
        flags = np.zeros(self.rig.n, dtype=np.uint32)
        if safe or self.estop:
            if self.hold is None:
                self.hold = self.rig.x.copy()
            x_d, i_d = self.hold, np.full(self.rig.n, self.failsafe)
            flags |= np.uint32(Status.SAFE_STATE | (Status.ESTOP if self.estop else 0))
        else:
            self.hold = None
        return self._channels(self.rig.step(as_batch(x_d, self.rig.n), as_batch(i_d, self.rig.n), h), flags)

    def _channels(self, si: dict, flags: np.ndarray) -> dict:
        out = {"status": si["status"] | flags}
        for name in ("displacement", "force", "current"):
            out[name], over = self.cal[name].to_channel(si[name])
            out["status"] |= over * _FLAG[Status.OVER_RANGE]
        return out
