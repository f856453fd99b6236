"""The controller block: one ``strategy`` parameter selects the control law (see ``laws``).

| strategy | law | drives |
|---|---|---|
| passive | I = 0 | the damper node's passive element (e.g. the ideal viscous C_p) |
| open_loop | I = I_ol | MR damper |
| onoff_skyhook | Eqs. 5-3/5-4, 5-9/5-10 (alpha) | MR damper |
| linearised | F_d = D v_rel (Eq. 5-1) + force generator | MR damper |
| linearised_skyhook | F_d = D v_c (Eq. 5-2) + force generator | MR damper |
| linearised_modified_skyhook | F_d = D s (Eq. 5-8) + force generator | MR damper |
| fully_active_skyhook / _modified_skyhook | F = D v_c / D s (Eqs. 5-5, 5-11) | ideal actuator |
| ideal_semiactive_skyhook / _modified_skyhook | F = D s if dissipative (Eqs. 5-6/7, 5-12/13) | ideal actuator |

Virtual sensors (Sec. 6.3.2, Fig. 6-6): ``sensor_delay_s`` delays the kinematic inputs (body,
wheel and damper velocities; the measured force is not delayed, it comes from the rig) and
``command_delay_s`` the outputs, by whole exchange steps (:mod:`mr_controllers.delay_line`).
Both are 0 outside HILS.

Computation delay (DESIGN 4): a digital controller's command reaches the damper one sample after
the measurements it was computed from, ``compute_delay_steps: 1`` (the default): the controller is
a sampled element, output k+1 = law(inputs k), with the law at rest as its initial tokens.  With
``compute_delay_steps: 0`` it is direct-feedthrough, output k = law(inputs k); its force feedback
``damper/force`` (a :attr:`~Controller.FEEDBACK` input) then closes an algebraic loop with the
damper, and the schedule (:mod:`mr_sim.dataflow`) puts that loop's token on it: the law reads the
force of step k-1.

Sensor faults (issue 19): where a state estimator (:mod:`mr_estimation`) feeds the velocities, it also publishes
``estimator/sensor_fault`` (0 while the accelerometer is plausible, else the fault's code: stuck, saturated, dropped
out); the controller then commands ``fallback_current`` and no force demand, the damper's passive fail-safe, for
as long as the fault is reported.  Without an estimator nobody publishes it and the input reads 0 (an optional input).

``damper/force_demand`` carries F_d (force-generator laws) or the ideal actuator's force
(benchmarks); it is 0 for passive, open-loop and on/off control.  The plain ``*_skyhook``
strategies use alpha = 0 whatever ``alpha`` is set to; ``onoff_skyhook`` honours ``alpha``
(Eqs. 5-9/5-10), as the thesis' quarter-car on/off controller does.
"""

from __future__ import annotations

import numpy as np

from mr_controllers import laws
from mr_controllers.delay_line import DelayLine, delay_samples
from mr_controllers.laws import FULLY_ACTIVE, HONOURS_ALPHA, IDEAL_SEMIACTIVE, STRATEGIES
from mr_core import kernels
from mr_core.block import Block, ParamSpec, column

SENSED = ("plant/body_velocity", "plant/wheel_velocity", "damper/velocity")  # delayed by sensor_delay_s
FAULT = "estimator/sensor_fault"  # the state estimator's sensor plausibility (0: the sensors are plausible)


class Controller(Block):
    """Semi-active MR damper controller: output k+1 = law(inputs k), or output k with ``compute_delay_steps: 0``.

    The outputs at t0 are the law at rest: 0 A (I_ol for ``open_loop``) and 0 N.
    """

    NAME = "controller"
    INPUTS = ("plant/body_velocity", "plant/wheel_velocity", "damper/velocity", "damper/force", FAULT)
    OUTPUTS = ("damper/current_cmd", "damper/force_demand")
    FEEDBACK = ("damper/force",)
    OPTIONAL = {FAULT: 0.0}  # no estimator in the graph: the velocities are the plant's own, nothing to distrust

    @classmethod
    def command_kind(cls, params) -> str:
        """What ``strategy`` drives (table above): nothing (passive), an MR damper's current, or an ideal actuator's
        force."""
        strategy = params.get("strategy", "passive")
        return "none" if strategy == "passive" else "force" if strategy in FULLY_ACTIVE + IDEAL_SEMIACTIVE \
            else "current"
    PARAMS = (
        ParamSpec("strategy", "passive", "control law", kind="str", choices=STRATEGIES,
                  batchable=False, runtime=True),
        ParamSpec("I_max", 2.0, "on/off 'on' current (Eqs. 5-3, 5-9) and force-generator current limit",
                  unit="A", lo=0.0, hi=2.0, runtime=True),
        ParamSpec("I_ol", 0.0, "open-loop constant current", unit="A", lo=0.0, hi=2.0, runtime=True),
        ParamSpec("alpha", 0.0, "modified skyhook weighting: 0 pure skyhook, 1 viscous (Eq. 5-8)",
                  lo=0.0, hi=1.0, runtime=True),
        ParamSpec("D", 3000.0, "set-point / ideal damping gain D, D_MR, D_IS, D_SAS (Eqs. 5-1, 5-2, 5-5, 5-6)",
                  unit="Ns/m", lo=0.0, hi=1e5, runtime=True),
        ParamSpec("G", 0.0015, "force generator feed-forward gain (Sec. 5.3; thesis value for its damper)",
                  unit="A/N", lo=0.0, hi=1.0, runtime=True),
        ParamSpec("B", 0.6, "force generator feedback gain (Sec. 5.3; thesis value for its damper)",
                  lo=0.0, hi=100.0, runtime=True),
        ParamSpec("sensor_delay_s", 0.0, "virtual-sensor delay of the velocity inputs (HILS, Sec. 6.3.2)",
                  unit="s", lo=0.0, hi=0.1, batchable=False),
        ParamSpec("command_delay_s", 0.0, "delay of the current and force demands (HILS on/off, Sec. 6.3.2)",
                  unit="s", lo=0.0, hi=0.1, batchable=False),
        ParamSpec("fallback_current", 0.0, "current commanded while the estimator reports a sensor fault "
                  f"('{FAULT}' > 0; the force demand is then 0): the damper's passive fail-safe", unit="A", lo=0.0,
                  hi=2.0, runtime=True),
        ParamSpec("compute_delay_steps", 1, "computation delay of the digital controller in exchange steps: 1 = "
                  "output k+1 from the measurements of step k (sampled), 0 = output k from step k (direct-"
                  "feedthrough; the damper force is then read one step late)", lo=0, hi=1, kind="int",
                  batchable=False),
    )

    @classmethod
    def feedthrough_outputs(cls, params):
        """Every output with ``compute_delay_steps: 0``, none with 1."""
        return cls.OUTPUTS if params["compute_delay_steps"] == 0 else ()

    def _reset(self, params, n):
        self._apply_runtime(params)
        zero = np.zeros(n)
        current = column(params["I_ol"], n) if params["strategy"] == "open_loop" else zero
        self._delays = None
        self._t0 = {"damper/current_cmd": current, "damper/force_demand": zero.copy()}
        return dict(self._t0)

    def _apply_runtime(self, params):
        self._strategy = params["strategy"]
        self._law_k = None  # the compiled law holds the gains it was built with

    def step(self, inputs, h):
        """Sampled: the law of the inputs of step k as output k+1.  Direct-feedthrough: the delay lines move on."""
        out = self._evaluate(inputs, h, advance=True)
        return {} if self.feedthrough else out

    def output(self, inputs, h):
        """Direct-feedthrough (``compute_delay_steps: 0``): the law of the inputs of step k as output k."""
        return self._evaluate(inputs, h, advance=False)

    def _evaluate(self, inputs, h, advance: bool) -> dict:
        """The law on the (virtually delayed) inputs, delayed by ``command_delay_s``; ``advance`` stores the
        step's samples in the delay lines."""
        if self._delays is None:  # the exchange step is known from the first step on
            p = self.params
            n = max([self.n] + [np.size(v) for v in inputs.values()])
            ds, dc = (delay_samples(p[k], h, k) for k in ("sensor_delay_s", "command_delay_s"))
            self._delays = ({t: DelayLine(ds, np.broadcast_to(inputs[t], (n,))) for t in SENSED} if ds else {},
                            {t: DelayLine(dc, np.broadcast_to(v, (n,))) for t, v in self._t0.items()} if dc else {})
        sensed, commanded = self._delays
        law_inputs = {**inputs, **{t: line.peek(inputs[t]) for t, line in sensed.items()}}
        if self._law_k is None and kernels.ENABLED:
            self.prepare(h)
        batch = max(np.size(v) for v in inputs.values())
        compiled = self._law_k is not None and batch == self.n
        out = self._compiled_law(law_inputs) if compiled else self._law(law_inputs)
        result = {**out, **{t: line.peek(out[t]) for t, line in commanded.items()}}
        if advance:
            for t, line in sensed.items():
                line.push(inputs[t])
            for t, line in commanded.items():
                line.push(out[t])
        return result

    def prepare(self, h: float) -> None:
        """With virtual-sensor delays (HILS) the delays stay numpy and the law runs compiled (:func:`laws.law_kernel`,
        the same arithmetic as :meth:`kernel`): built and compiled here, before a realtime run starts."""
        p = self.params
        if not kernels.ENABLED or not (p["sensor_delay_s"] or p["command_delay_s"]):
            return
        state = self._law_state()
        ins = tuple(np.zeros(self.n) for _ in self.INPUTS)
        outs = tuple(np.zeros(self.n) for _ in self.OUTPUTS)
        fn = laws.law_kernel.compiled
        fn(state, ins, outs, h)
        self._law_k = (fn, state, ins, outs)

    def _compiled_law(self, inputs) -> dict:
        fn, state, ins, outs = self._law_k
        for arr, t in zip(ins, self.INPUTS):
            arr[:] = inputs.get(t, self.OPTIONAL.get(t))
        fn(state, ins, outs, 0.0)
        return {t: o.copy() for t, o in zip(self.OUTPUTS, outs)}

    def kernel(self, h: float) -> kernels.Kernel | None:
        """The compiled law (:func:`laws.law_kernel`; nothing to advance when direct-feedthrough); none with
        virtual-sensor delays (a HILS setting)."""
        p = self.params
        if p["sensor_delay_s"] or p["command_delay_s"]:
            return None
        if self.feedthrough:
            return kernels.Kernel(kernels.nothing, ())
        return kernels.Kernel(laws.law_kernel, self._law_state())

    def output_kernel(self, h: float) -> kernels.Kernel | None:
        """The compiled law as the output of a direct-feedthrough controller; none with virtual-sensor delays."""
        p = self.params
        if not self.feedthrough or p["sensor_delay_s"] or p["command_delay_s"]:
            return None
        return kernels.Kernel(laws.law_kernel, self._law_state())

    def _law_args(self) -> tuple:
        """The strategy code and gains of :func:`laws.law`: alpha is 0 unless the strategy honours it."""
        p = self.params
        alpha = p["alpha"] if self._strategy in HONOURS_ALPHA else 0.0
        return (STRATEGIES.index(self._strategy), alpha, p["I_max"], p["I_ol"], p["D"], p["G"], p["B"],
                p["fallback_current"])

    def _law_state(self) -> tuple:
        """The law kernel's constants: strategy code and gains, per batch element."""
        code, *gains = self._law_args()
        return (np.array([code]), *(column(v, self.n) for v in gains))

    def _law(self, inputs):
        """:func:`laws.law` on the batch arrays (the numpy path of :meth:`step`)."""
        v_c = inputs["plant/body_velocity"]
        n = max(self.n, np.size(v_c))
        current, demand = laws.supervised_law(*self._law_args(), v_c, inputs["damper/velocity"],
                                              inputs["damper/force"], inputs.get(FAULT, self.OPTIONAL[FAULT]))
        return {"damper/current_cmd": _col(current, n), "damper/force_demand": _col(demand, n)}


def _col(x, n: int) -> np.ndarray:
    """``x`` (a scalar, ``(1,)`` or ``(n,)``) as a read-only ``(n,)`` float array: a view when it is one already (the
    law may return a parameter), else filled (cheaper than ``np.broadcast_to`` at batch size one)."""
    if type(x) is np.ndarray and x.shape == (n,) and x.dtype == np.float64:
        x = x.view()
    else:
        x = np.full(n, x, dtype=float)
    x.flags.writeable = False
    return x
