"""Compiled step kernels: the optional numba path of the offline engine (DESIGN 2, issue 7).

A block's numpy ``step`` is the reference; it stays the only path where numba is missing or
disabled.  A block may also offer a *kernel*: a module-level function compiled with
:func:`kernel` (``numba.njit``) that advances the same equations in place, one batch element
at a time, with the signature::

    fn(state: tuple, inputs: tuple[(n,) ...], outputs: tuple[(n,) ...], h: float) -> None

``inputs`` are the block's ``INPUTS`` and ``outputs`` its ``OUTPUTS``, in declaration order;
``state`` holds the block's own arrays (its state and cached constants), updated in place, so
that after a compiled run the block continues with the numpy ``step`` from where it stopped.
:meth:`mr_core.block.Block.kernel` returns a :class:`Kernel` (or ``None``: no compiled path).

One law for both paths: a function marked :func:`jitable` is elementwise numpy code that the
numpy step calls on ``(n,)`` arrays and a kernel calls per batch element, numba compiling it for
scalars; :func:`where` is its selection (``numpy.where`` on arrays, a conditional on scalars).

Why numba: at batch size 1 a numpy step costs one interpreter dispatch (~1 us) per array
operation, about 100 us per quarter-car step; a compiled loop over the whole run costs a few
us per step with the same arithmetic (bench/bench_offline.py).  It is a declared dependency of
the workspace (requirements.lock); ``MRS_NUMBA=0`` in the environment disables it, and an
import failure falls back to numpy with the same results to rounding (tests/test_kernels.py).
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

#: True when compiled kernels are in use (numba installed and not disabled by MRS_NUMBA=0).  numba
#: itself is imported only when a kernel is first compiled, so the ROS nodes (which step with
#: numpy) do not pay its start-up time and memory.
ENABLED = importlib.util.find_spec("numba") is not None and os.environ.get("MRS_NUMBA", "1") != "0"


class Kernel(NamedTuple):
    """A block's compiled step: ``fn(state, inputs, outputs, h)`` and its ``state`` arrays."""

    fn: LazyKernel
    state: tuple


class LazyKernel:
    """A kernel function, compiled with ``numba.njit`` (cached on disk) on first use of :attr:`compiled`."""

    def __init__(self, fn: Callable) -> None:
        self.py_func = fn
        self.__module__, self.__name__, self.__doc__ = fn.__module__, fn.__name__, fn.__doc__
        self._compiled = None

    @property
    def compiled(self) -> Callable:
        """The numba dispatcher (compiles on the first call with given argument types)."""
        if self._compiled is None:
            import numba

            _register_jitables()
            self._compiled = numba.njit(cache=True, nogil=True, error_model="numpy")(self.py_func)
        return self._compiled


def kernel(fn: Callable) -> LazyKernel:
    """Mark ``fn`` as a kernel (see the module docstring); compiled on first use."""
    return LazyKernel(fn)


@kernel
def nothing(state, inputs, outputs, h):
    """The step kernel of a block without state and without sampled outputs (e.g. a viscous damper: all its
    work is its output kernel)."""


#: Jitables not yet registered with numba -> the function numba compiles where a kernel calls them.
_PENDING: dict[Callable, Callable] = {}


def jitable(fn: Callable) -> Callable:
    """Mark ``fn``, elementwise numpy code, as callable from kernels too; ``fn`` itself is unchanged.

    In a kernel numba compiles ``fn`` for scalars, so it may use arithmetic, comparisons, ``numpy.abs``,
    ``minimum``, ``maximum``, ``tanh`` (ufuncs, scalar in numba), other jitables and :func:`where`.
    numba's on-disk cache of a kernel sees changes to the kernel's own file only, not to the functions
    it calls: keep a jitable in the file of the kernels that call it.
    """
    _PENDING[fn] = fn
    return fn


def where(cond, a, b):
    """``a`` where ``cond`` holds, else ``b``: ``numpy.where`` on arrays, ``a if cond else b`` in a kernel
    (numba's ``numpy.where`` of scalars returns an array).  The one jitable kept apart from its kernels: a
    change to its scalar form needs numba's caches cleared."""
    return np.where(cond, a, b)


def _where_scalar(cond, a, b):
    return a if cond else b


_PENDING[where] = _where_scalar


def _register_jitables() -> None:
    """Have numba compile each pending jitable (once) wherever a kernel calls it."""
    from numba.extending import overload

    while _PENDING:
        fn, scalar = _PENDING.popitem()
        overload(fn, jit_options={"error_model": "numpy"}, strict=False)(_typer(scalar))


def _typer(scalar: Callable) -> Callable:
    """numba's typing function of an overload that compiles ``scalar`` for any argument types."""
    return lambda *args, **kwargs: scalar
