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

``damper/force_demand`` carries F_d (force-generator laws) or the ideal actuator's force
(benchmarks); it is 0 for passive, open-loop and on/off control.  The plain ``*_skyhook``
strategies use alpha = 0 whatever ``alpha`` is set to; ``onoff_skyhook`` honours ``alpha``
(Eqs. 5-9/5-10), as the thesis' quarter-car on/off controller does.
"""

from __future__ import annotations

import numpy as np

from mr_controllers import laws
from mr_controllers.delay_line import DelayLine, delay_samples
from mr_core import kernels
from mr_core.block import Block, ParamSpec, column

FORCE_GENERATOR = ("linearised", "linearised_skyhook", "linearised_modified_skyhook")
FULLY_ACTIVE = ("fully_active_skyhook", "fully_active_modified_skyhook")
IDEAL_SEMIACTIVE = ("ideal_semiactive_skyhook", "ideal_semiactive_modified_skyhook")
SENSED = ("plant/body_velocity", "plant/wheel_velocity", "damper/velocity")  # delayed by sensor_delay_s
STRATEGIES = ("passive", "open_loop", "onoff_skyhook", *FORCE_GENERATOR, *FULLY_ACTIVE, *IDEAL_SEMIACTIVE)


class Controller(Block):
    """Semi-active MR damper controller (Jacobi element: output k+1 = law(inputs k)).

    The initial tokens at t0 are the law at rest: 0 A (I_ol for ``open_loop``) and 0 N.
    """

    NAME = "controller"
    INPUTS = ("plant/body_velocity", "plant/wheel_velocity", "damper/velocity", "damper/force")
    OUTPUTS = ("damper/current_cmd", "damper/force_demand")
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
    )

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
        if self._delays is None:  # the exchange step is known from the first step on
            p = self.params
            n = max([self.n] + [np.size(v) for v in inputs.values()])
            ds, dc = (delay_samples(p[k], h, k) for k in ("sensor_delay_s", "command_delay_s"))
            self._delays = ({t: DelayLine(ds, np.broadcast_to(inputs[t], (n,))) for t in SENSED} if ds else {},
                            {t: DelayLine(dc, np.broadcast_to(v, (n,))) for t, v in self._t0.items()} if dc else {})
        sensed, commanded = self._delays
        law_inputs = {**inputs, **{t: line(inputs[t]) for t, line in sensed.items()}}
        if self._law_k is None and kernels.ENABLED:
            self.prepare(h)
        batch = max(np.size(v) for v in inputs.values())
        compiled = self._law_k is not None and batch == self.n
        out = self._compiled_law(law_inputs) if compiled else self._law(law_inputs)
        return {**out, **{t: line(out[t]) for t, line in commanded.items()}}

    def prepare(self, h: float) -> None:
        """With virtual-sensor delays (HILS) the delays stay numpy and the law runs compiled (:func:`_law_kernel`,
        the same arithmetic as :meth:`kernel`): built and compiled here, before a realtime run starts."""
        p = self.params
        if not kernels.ENABLED or not (p["sensor_delay_s"] or p["command_delay_s"]):
            return
        state = self._law_state()
        ins = tuple(np.zeros(self.n) for _ in self.INPUTS)
        outs = tuple(np.zeros(self.n) for _ in self.OUTPUTS)
        fn = _law_kernel.compiled
        fn(state, ins, outs, h)
        self._law_k = (fn, state, ins, outs)

    def _compiled_law(self, inputs) -> dict:
        fn, state, ins, outs = self._law_k
        for arr, t in zip(ins, self.INPUTS):
            arr[:] = inputs[t]
        fn(state, ins, outs, 0.0)
        return {t: o.copy() for t, o in zip(self.OUTPUTS, outs)}

    def kernel(self, h: float) -> kernels.Kernel | None:
        """The compiled law (:func:`_law_kernel`); none with virtual-sensor delays (a HILS setting)."""
        p = self.params
        if p["sensor_delay_s"] or p["command_delay_s"]:
            return None
        return kernels.Kernel(_law_kernel, self._law_state())

    def _law_state(self) -> tuple:
        """The law kernel's constants: strategy code and gains, per batch element."""
        p = self.params
        code = STRATEGIES.index(self._strategy)
        alpha = p["alpha"] if code in _ALPHA_CODES else 0.0
        gains = tuple(column(v, self.n) for v in (alpha, p["I_max"], p["I_ol"], p["D"], p["G"], p["B"]))
        return (np.array([code]), *gains)

    def _law(self, inputs):
        p = self.params
        strategy = self._strategy
        v_c = inputs["plant/body_velocity"]
        v_rel = inputs["damper/velocity"]
        n = max(self.n, np.size(v_c))
        zero = np.zeros(n)
        alpha = p["alpha"] if strategy.endswith("modified_skyhook") or strategy == "onoff_skyhook" else 0.0
        if strategy == "linearised":
            s = v_rel
        else:
            s = laws.modified_skyhook_velocity(v_c, v_rel, alpha)
        if strategy == "onoff_skyhook":
            return {"damper/current_cmd": _col(laws.onoff_current(v_c, v_rel, alpha, p["I_max"]), n),
                    "damper/force_demand": zero}
        if strategy in FORCE_GENERATOR:
            f_d = p["D"] * s
            current = laws.force_generator_current(f_d, inputs["damper/force"], v_rel, p["G"], p["B"], p["I_max"])
            return {"damper/current_cmd": _col(current, n), "damper/force_demand": _col(f_d, n)}
        if strategy in FULLY_ACTIVE:
            return {"damper/current_cmd": zero, "damper/force_demand": _col(p["D"] * s, n)}
        if strategy in IDEAL_SEMIACTIVE:
            return {"damper/current_cmd": zero,
                    "damper/force_demand": _col(laws.semi_active_clip(p["D"] * s, v_rel), n)}
        current = column(p["I_ol"], n) if strategy == "open_loop" else zero
        return {"damper/current_cmd": current, "damper/force_demand": zero}


def _col(x, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(x, dtype=float), (n,))


#: Strategy codes of the compiled law (indices into STRATEGIES) that honour ``alpha``.
_ALPHA_CODES = tuple(i for i, s in enumerate(STRATEGIES) if s.endswith("modified_skyhook") or s == "onoff_skyhook")
_OPEN_LOOP, _ONOFF, _LINEARISED = (STRATEGIES.index(s) for s in ("open_loop", "onoff_skyhook", "linearised"))
_FG = tuple(STRATEGIES.index(s) for s in FORCE_GENERATOR)
_FA = tuple(STRATEGIES.index(s) for s in FULLY_ACTIVE)
_IS = tuple(STRATEGIES.index(s) for s in IDEAL_SEMIACTIVE)


@kernels.kernel
def _law_kernel(state, inputs, outputs, h):
    """:meth:`Controller._law` per batch element (compiled by numba); the equations are in ``laws``."""
    code_, alpha, i_max, i_ol, gain_d, gain_g, gain_b = state
    code = code_[0]
    v_c, _, v_rel, force = inputs
    current, demand = outputs
    for i in range(v_c.size):
        s = v_rel[i] if code == _LINEARISED else alpha[i] * v_rel[i] + (1.0 - alpha[i]) * v_c[i]
        cur, f_d = 0.0, 0.0
        if code == _ONOFF:
            cur = i_max[i] if s * v_rel[i] > 0.0 else 0.0
        elif code in _FG:
            f_d = gain_d[i] * s
            mag = abs(f_d)
            if f_d * v_rel[i] > 0.0:
                cur = min(max(gain_g[i] * (mag + gain_b[i] * (mag - abs(force[i]))), 0.0), i_max[i])
        elif code in _FA:
            f_d = gain_d[i] * s
        elif code in _IS:
            f_d = gain_d[i] * s
            f_d = f_d if f_d * v_rel[i] > 0.0 else 0.0
        elif code == _OPEN_LOOP:
            cur = i_ol[i]
        current[i] = cur
        demand[i] = f_d
