"""Ideal linear viscous damper: the passive benchmark of thesis Sec. 5.5.1 (Fig. 5-7(a)).

``F = C_p v`` (N, positive resisting extension, v the extension rate in m/s).  The thesis tunes
``C_p`` to optimise the passive isolator, so it is a runtime parameter.  As a Jacobi block the
output at ``t_k + h`` uses the velocity input held over the step, ``F_{k+1} = C_p v_k``; the
initial output is 0.  The current command is accepted for contract compatibility and ignored.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from mr_core import kernels
from mr_core.block import Block, ParamSpec, column


class ViscousDamper(Block):
    """Passive viscous damper ``F = C_p v`` (thesis Sec. 5.5.1)."""

    NAME = "viscous_damper"
    INPUTS = ("damper/displacement", "damper/velocity", "damper/current_cmd")
    OUTPUTS = ("damper/force",)
    PARAMS = (
        ParamSpec("C_p", 2000.0, "passive damping coefficient C_p of the benchmark damper (thesis Sec. 5.5.1)",
                  "Ns/m", 0.0, 1.0e5, runtime=True),
    )

    def _reset(self, params: dict, n: int) -> dict:
        return {"damper/force": np.zeros(n)}

    def step(self, inputs: Mapping[str, np.ndarray], h: float) -> dict:
        """Return ``F(t + h) = C_p v_k`` (N) for the velocity ``v_k`` (m/s) held over the step."""
        force = np.empty(self.n)
        np.multiply(self.params["C_p"], inputs["damper/velocity"], out=force)
        return {"damper/force": force}

    def kernel(self, h: float) -> kernels.Kernel:
        """The compiled step (:func:`_step_kernel`)."""
        return kernels.Kernel(_step_kernel, (column(self.params["C_p"], self.n),))


@kernels.kernel
def _step_kernel(state, inputs, outputs, h):
    """:meth:`ViscousDamper.step` per batch element: ``F_{k+1} = C_p v_k`` (compiled by numba)."""
    c_p = state[0]
    v = inputs[1]
    force = outputs[0]
    for i in range(force.size):
        force[i] = c_p[i] * v[i]
