"""Exact step integration of a linear plant with the damper force held (DESIGN 4).

The plant ``x' = A x + b_z z_r + b_v v_r + b_F F`` is integrated exactly over one exchange step
[t_k, t_k + h]: the damper force F is held (zero-order hold) and the road moves with its held
velocity, ``z_r(t) = z_r(t_k) + v_r(t_k) (t - t_k)`` (first-order hold, consistent with the
velocity the road publishes).  With the augmented state ``s = [x, z_r, v_r, F]``,

    s' = M s,   M = [[A, b_z, b_v, b_F], [0, 0, 1, 0], [0, 0, 0, 0], [0, 0, 0, 0]],

so one step is ``s_{k+1} = expm(M h) s_k`` and every output is a fixed linear map ``y = C s``.
The transition matrix is computed once per parameter set (scipy.linalg.expm, batched).

The accelerations (``FEEDTHROUGH``) are direct-feedthrough outputs (DESIGN 4): the acceleration
at ``t_k`` is that of the state at ``t_k`` with the force and road of ``t_k``, ``y_k = C [x_k, u_k]``
(:meth:`LinearPlant.output`), so it feels the damper force of the same instant; the other
outputs are sampled, ``y_{k+1} = C s_{k+1}`` after the step.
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
    FEEDTHROUGH = ("plant/body_acceleration",)
    STATES: tuple[str, ...] = ()

    def _matrices(self, p: dict, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(M, C)``: augmented system matrix (n, na, na) and output map (n, ny, na)."""
        raise NotImplementedError

    def _reset(self, params: dict, n: int) -> dict:
        M, C = self._matrices(params, n)
        self._h = None
        self._M = M
        rows = {name: i for i, name in enumerate(self.OUTPUTS)}
        self._sampled = [t for t in self.OUTPUTS if t not in self.FEEDTHROUGH]
        self._C = np.ascontiguousarray(C[:, [rows[t] for t in self._sampled]])
        self._C_ft = np.ascontiguousarray(C[:, [rows[t] for t in self.FEEDTHROUGH]])
        self._s = np.zeros((n, M.shape[-1]))
        self._s_now = np.zeros_like(self._s)  # scratch of :meth:`output`: the state with the inputs of t_k
        return {**self._outputs(), **self.output({t: np.zeros(n) for t in PLANT_INPUTS}, 0.0)}

    def _outputs(self) -> dict:
        y = np.einsum("...ij,...j->...i", self._C, self._s)
        return {name: y[:, i].copy() for i, name in enumerate(self._sampled)}

    def output(self, inputs, h) -> dict:
        """The accelerations at ``t_k``: ``C_ft [x_k, z_r,k, v_r,k, F_k]`` with the inputs of ``t_k``."""
        ns = len(self.STATES)
        s = self._s_now
        s[:, :ns] = self._s[:, :ns]
        for j, name in enumerate(PLANT_INPUTS):
            s[:, ns + j] = inputs[name]
        y = np.einsum("...ij,...j->...i", self._C_ft, s)
        return {name: y[:, i].copy() for i, name in enumerate(self.FEEDTHROUGH)}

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
        return kernels.Kernel(_step_kernel, (self._s, np.ascontiguousarray(self.transition(h)), self._C,
                                             np.empty(self._s.shape[1])))

    def output_kernel(self, h: float) -> kernels.Kernel:
        """The compiled output (:func:`_output_kernel`), on the state array :meth:`kernel` advances."""
        self._s = np.ascontiguousarray(self._s)
        return kernels.Kernel(_output_kernel, (self._s, self._C_ft))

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


@kernels.kernel
def _output_kernel(state, inputs, outputs, h):
    """:meth:`LinearPlant.output` per batch element: ``y = C_ft [x_k, u_k]`` (compiled by numba)."""
    s, c = state
    na = s.shape[1]
    ns = na - len(inputs)
    for i in range(s.shape[0]):
        r = 0
        for out in outputs:
            acc = 0.0
            for q in range(ns):
                acc += c[i, r, q] * s[i, q]
            j = ns
            for x in inputs:
                acc += c[i, r, j] * x[i]
                j += 1
            out[i] = acc
            r += 1
