"""Open-loop yield-stress control of the MR landing gear (thesis Secs. 3.6.5, 3.7).

The MR valve's yield stress is held at a constant ``tau_y`` throughout the impact (open loop,
as in Figs. 3-12, 3-16 and 3-18); ``tau_y`` can be changed while running, e.g. between drops.
The strut motion is an input so that the node fires in step with the drop-test plant (and so
that closed-loop laws can replace this one with the same topics).
"""

from __future__ import annotations

import numpy as np

from mr_core import kernels
from mr_core.block import Block, ParamSpec, column


class YieldStressController(Block):
    NAME = "yield_stress_open_loop"
    INPUTS = ("landing/strut_displacement", "landing/strut_velocity")
    OUTPUTS = ("landing/yield_stress_cmd",)
    PARAMS = (
        ParamSpec("tau_y", 55e3, "commanded MR fluid yield stress (55 kPa: the I-23 worst case, Sec. 3.6)",
                  unit="Pa", lo=0.0, hi=2e5, runtime=True),
    )

    def _reset(self, params, n):
        return {"landing/yield_stress_cmd": column(params["tau_y"], n)}

    def step(self, inputs, h):
        n = max(self.n, np.size(inputs["landing/strut_velocity"]))
        return {"landing/yield_stress_cmd": column(self.params["tau_y"], n)}

    def kernel(self, h: float) -> kernels.Kernel:
        """The compiled step (:func:`_step_kernel`): the held yield stress (a new ``tau_y`` takes a new kernel, as
        the nodes and the engine ask for one per run or parameter change)."""
        return kernels.Kernel(_step_kernel, (np.array(column(self.params["tau_y"], self.n), dtype=float),))


@kernels.kernel
def _step_kernel(state, inputs, outputs, h):
    """:meth:`YieldStressController.step` per batch element: ``tau_y`` held (Pa)."""
    tau, out = state[0], outputs[0]
    for i in range(out.size):
        out[i] = tau[i]
