"""Exact step integration of a linear plant with the damper force held (DESIGN 4).

The plant ``x' = A x + b_z z_r + b_v v_r + b_F F`` is integrated exactly over one exchange step
[t_k, t_k + h]: the damper force F is held (zero-order hold) and the road moves with its held
velocity, ``z_r(t) = z_r(t_k) + v_r(t_k) (t - t_k)`` (first-order hold, consistent with the
velocity the road publishes).  With the augmented state ``s = [x, z_r, v_r, F]``,

    s' = M s,   M = [[A, b_z, b_v, b_F], [0, 0, 1, 0], [0, 0, 0, 0], [0, 0, 0, 0]],

so one step is ``s_{k+1} = expm(M h) s_k`` and every output is a fixed linear map ``y = C s``.
The transition matrix is computed once per parameter set (scipy.linalg.expm, batched).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from mr_core import kernels
from mr_core.block import Block

#: Inputs every linear plant takes, in augmented-state order after the plant's own states.
PLANT_INPUTS = ("road/displacement", "road/velocity", "damper/force")


class LinearPlant(Block):
    """Base of the linear plants: subclasses give ``STATES`` and ``_matrices``."""

    INPUTS = PLANT_INPUTS
    STATES: tuple[str, ...] = ()

    def _matrices(self, p: dict, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(M, C)``: augmented system matrix (n, na, na) and output map (n, ny, na)."""
        raise NotImplementedError

    def _reset(self, params: dict, n: int) -> dict:
        M, C = self._matrices(params, n)
        self._h = None
        self._M = M
        self._C = C
        self._s = np.zeros((n, M.shape[-1]))
        return self._outputs()

    def _outputs(self) -> dict:
        y = np.einsum("...ij,...j->...i", self._C, self._s)
        return {name: y[:, i].copy() for i, name in enumerate(self.OUTPUTS)}

    def transition(self, h: float) -> np.ndarray:
        """The exact one-step transition ``expm(M h)`` (cached for the last ``h``)."""
        if self._h != h:
            self._phi = expm(self._M * h)
            self._h = h
        return self._phi

    def step(self, inputs, h):
        ns = len(self.STATES)
        s = self._s
        for j, name in enumerate(PLANT_INPUTS):
            s[:, ns + j] = inputs[name]
        self._s = np.einsum("...ij,...j->...i", self.transition(h), s)
        return self._outputs()

    def kernel(self, h: float) -> kernels.Kernel:
        """The compiled step (:func:`_step_kernel`): ``s_{k+1} = expm(M h) s_k``, ``y = C s``."""
        self._s = np.ascontiguousarray(self._s)
        return kernels.Kernel(_step_kernel, (self._s, np.ascontiguousarray(self.transition(h)),
                                             np.ascontiguousarray(self._C), np.empty(self._s.shape[1])))

    @property
    def state(self) -> dict:
        """The plant states at the current time, by name."""
        return {name: self._s[:, i].copy() for i, name in enumerate(self.STATES)}


def augmented(A: np.ndarray, b_z: np.ndarray, b_v: np.ndarray, b_F: np.ndarray) -> np.ndarray:
    """Assemble the augmented matrix M of the module docstring for batched (n, ns, ns) A."""
    n, ns, _ = A.shape
    M = np.zeros((n, ns + 3, ns + 3))
    M[:, :ns, :ns] = A
    M[:, :ns, ns] = b_z
    M[:, :ns, ns + 1] = b_v
    M[:, :ns, ns + 2] = b_F
    M[:, ns, ns + 1] = 1.0
    return M


@kernels.kernel
def _step_kernel(state, inputs, outputs, h):
    """:meth:`LinearPlant.step` per batch element (compiled by numba); ``h`` is fixed by the transition."""
    s, phi, c, tmp = state
    na = s.shape[1]
    for i in range(s.shape[0]):
        j = na - len(inputs)
        for x in inputs:
            s[i, j] = x[i]
            j += 1
        for r in range(na):
            acc = 0.0
            for q in range(na):
                acc += phi[i, r, q] * s[i, q]
            tmp[r] = acc
        for r in range(na):
            s[i, r] = tmp[r]
        r = 0
        for out in outputs:
            acc = 0.0
            for q in range(na):
                acc += c[i, r, q] * s[i, q]
            out[i] = acc
            r += 1
