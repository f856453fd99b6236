"""Counter-based Gaussian noise: a standard-normal sample as a pure function of four counters.

``normal(seed, stream, index, k)`` is the noise of batch element ``index`` in stream ``stream`` at step ``k``
of a run seeded ``seed``.  There is no generator state: the same four integers always give the same float64, so
a block's :meth:`~mr_core.block.Block.output` (which must not change the state) and its
:meth:`~mr_core.block.Block.step` can both compute the noise of step ``k``; a batch element's noise does not
depend on the batch size or on how many other streams are drawn; a run restarted at step ``k`` continues
with the samples it would have had.

Method.
  * Hash: the four counters are absorbed one after another by splitmix64's output function (Steele, Lea &
    Flood 2014, "Fast splittable pseudorandom number generators"; Stafford's *Mix13* finaliser, a bijection of
    the 64-bit words), ``key = mix(mix(mix(mix(seed) ^ stream) ^ index) ^ k)`` with ``mix(z)`` the finaliser of
    ``z + 0x9E3779B97F4A7C15``; the two words ``mix(key)`` and ``mix(key + 0x9E3779B97F4A7C15)`` (splitmix64's
    next two outputs from the state ``key``) give 53-bit integers ``v = (word1 >> 11) + 1`` in [1, 2^53] and
    ``w = word2 >> 11`` in [0, 2^53): the uniforms ``u1 = v 2^-53`` in (0, 1] and ``u2 = w 2^-53`` in [0, 1).
  * Box-Muller: ``z = sqrt(-2 ln u1) cos(2 pi u2)`` (one sample per counter; the sine partner is not used).

Bit-identical on both paths.  :func:`normal` runs the elementwise code on numpy arrays; a numba kernel runs the
same code on scalars (:func:`normal_scalar`, a :func:`mr_core.kernels.jitable`; :func:`noise_kernel` is the
kernel of a plain noise source).  Integer operations are exact on both.  numpy's ``log``/``exp``/``cos``/``sin``
(its SIMD implementations on this AVX-512 machine) differ from libm's, which numba calls, in the last bit, so
the logarithm and the cosine here use only ``+ - * /`` and ``sqrt``, which IEEE 754 rounds correctly everywhere
(numba compiles without fast-math, so nothing is fused into FMAs), with their range reductions done exactly on the
integers:

  * ``ln u1``: the exponent comes from the bit length of the integer ``v`` (a binary search with shifts), the
    mantissa ``m = v 2^-e`` (a multiplication by a power of two, exact) is brought into [sqrt(1/2), sqrt(2)),
    and ``ln m = 2 atanh(s) = 2 (s + s^3/3 + ... + s^23/23)``, ``s = (m - 1)/(m + 1)``, ``|s| <= 0.172``
    (truncation below 1e-18); ``e ln 2`` with the two-part constant of fdlibm (Cody & Waite).  Relative
    error a few 1e-16 against ``numpy.log`` (test_noise.py).
  * ``cos(2 pi u2)``: the quadrant comes from the top bits of ``w`` (shifted by an eighth of a turn), the
    reduced angle ``|phi| <= pi/4`` from the remaining 51 bits exactly, then the Taylor polynomials of
    ``cos`` (to phi^18) and ``sin`` (to phi^17) by Horner (truncation below 1e-16).  Absolute error about
    1e-16 against ``numpy.cos``.

So the samples are accurate to ~1e-15 relative, and numpy and numba agree exactly (``==``, test_noise.py).

Kernel caching.  numba's on-disk cache of a kernel is keyed on the kernel's own file only
(:func:`mr_core.kernels.jitable`), so a kernel in another file that calls :func:`normal_scalar` would keep
stale machine code after an edit here.  Such a kernel closes over :data:`SOURCE_DIGEST` (a digest of this
file), which numba's cache index hashes with the kernel's bytecode: an edit here recompiles it (as
:mod:`mr_estimation.sensors` does).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from mr_core import kernels

#: A digest of this file's source: the cache key that kernels in other files calling :func:`normal_scalar`
#: close over (the module docstring, "Kernel caching").
SOURCE_DIGEST = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]

_GAMMA = np.uint64(0x9E3779B97F4A7C15)  # splitmix64's increment, 2^64 / golden ratio
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11, _S51 = (np.uint64(s) for s in (30, 27, 31, 11, 51))
_ZERO, _ONE = np.uint64(0), np.uint64(1)
_SHIFTS = tuple(np.uint64(s) for s in (32, 16, 8, 4, 2, 1))  # binary search of the bit length
_EIGHTH = np.uint64(1 << 50)  # an eighth of a turn in units of 2^-53 turns
_MASK53 = np.uint64((1 << 53) - 1)
_MASK51 = np.uint64((1 << 51) - 1)
_TWO50 = float(1 << 50)
_POW2 = 2.0 ** -np.arange(64.0)  # 2^-e, exact
_SQRT2 = float(np.sqrt(2.0))
_LN2_HI = 6.93147180369123816490e-01  # fdlibm: ln 2 = hi + lo, hi with trailing zero bits (e * hi exact)
_LN2_LO = 1.90821492927058770002e-10
_TURN = 2.0 * np.pi * 2.0**-53  # radians per unit of w
# 2 atanh(s) = 2 s sum z^j / (2 j + 1), z = s^2, j = 0..11
_A = tuple(1.0 / (2.0 * j + 1.0) for j in range(12))
# cos: sum (-1)^j z^j / (2j)!, j = 0..9; sin: phi sum (-1)^j z^j / (2j+1)!, j = 0..8 (z = phi^2)
_C = tuple((-1.0) ** j / float(np.prod(np.arange(1.0, 2 * j + 1))) for j in range(10))
_S = tuple((-1.0) ** j / float(np.prod(np.arange(1.0, 2 * j + 2))) for j in range(9))


@kernels.jitable
def mix(z):
    """splitmix64's output for the state ``z``: Stafford's Mix13 finaliser of ``z + 0x9E3779B97F4A7C15`` (uint64,
    wrapping; a bijection)."""
    z = z + _GAMMA
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@kernels.jitable
def key(seed, stream, index, k):
    """The 64-bit key of the counters (all uint64): each absorbed by :func:`mix` in turn."""
    return mix(mix(mix(mix(seed) ^ stream) ^ index) ^ k)


@kernels.jitable
def log_u53(v):
    """``ln(v 2^-53)`` for the integer ``v`` (uint64) in [1, 2^53], from ``+ - * /`` only (module docstring)."""
    x = v
    e = _ZERO
    for s in _SHIFTS:  # e = floor(log2 v): its bit length - 1
        big = (x >> s) != _ZERO
        x = kernels.where(big, x >> s, x)
        e = e + kernels.where(big, s, _ZERO)
    m = (v * 1.0) * _POW2[e]  # v 2^-e in [1, 2): exact
    high = m > _SQRT2
    m = kernels.where(high, m * 0.5, m)  # [sqrt(1/2), sqrt(2))
    ex = (e * 1.0 + kernels.where(high, 1.0, 0.0)) - 53.0  # v 2^-53 = m 2^ex
    s = (m - 1.0) / (m + 1.0)
    z = s * s
    p = _A[11]
    for j in range(10, -1, -1):
        p = p * z + _A[j]
    return ex * _LN2_HI + (ex * _LN2_LO + 2.0 * s * p)


@kernels.jitable
def cos_turn53(w):
    """``cos(2 pi w 2^-53)`` for the integer ``w`` (uint64) in [0, 2^53), from ``+ - * /`` only (module docstring)."""
    t = (w + _EIGHTH) & _MASK53
    q = t >> _S51  # quadrant of the angle + pi/4
    phi = ((t & _MASK51) * 1.0 - _TWO50) * _TURN  # angle - q pi/2, in [-pi/4, pi/4): exact integer part
    z = phi * phi
    c = _C[9]
    for j in range(8, -1, -1):
        c = c * z + _C[j]
    s = _S[8]
    for j in range(7, -1, -1):
        s = s * z + _S[j]
    s = s * phi
    return kernels.where(q == _ZERO, c, kernels.where(q == _ONE, -s, kernels.where(q == _ONE + _ONE, -c, s)))


@kernels.jitable
def normal_u64(seed, stream, index, k):
    """The standard-normal sample of the counters (uint64 arrays or scalars): Box-Muller on the two uniforms of
    :func:`key` (module docstring)."""
    base = key(seed, stream, index, k)
    v = (mix(base) >> _S11) + _ONE
    w = mix(base + _GAMMA) >> _S11
    return np.sqrt(-2.0 * log_u53(v)) * cos_turn53(w)


@kernels.jitable
def normal_scalar(seed, stream, index, k):
    """:func:`normal` of four non-negative integers, for kernels (numba compiles it for scalars)."""
    return normal_u64(np.uint64(seed), np.uint64(stream), np.uint64(index), np.uint64(k))


def normal(seed, stream, index, k) -> np.ndarray:
    """Standard-normal samples of the counters ``seed``, ``stream``, ``index`` (batch element) and ``k`` (step):
    non-negative integers (ints, integral floats or arrays of them, below 2^53 for floats), broadcast together;
    a float64 array of the broadcast shape.  Bit-identical to :func:`normal_scalar` in a kernel."""
    args = np.broadcast_arrays(*(np.asarray(x) for x in (seed, stream, index, k)))
    for x in args:
        if x.dtype.kind not in "biuf" or np.any(x < 0) or (x.dtype.kind == "f" and np.any(x != np.floor(x))):
            raise ValueError(f"noise counters must be non-negative integers; got {x!r}")
    shape = args[0].shape
    flat = [np.ascontiguousarray(x, dtype=np.uint64).reshape(-1) if x.dtype.kind != "f"
            else x.reshape(-1).astype(np.uint64) for x in args]
    return normal_u64(*flat).reshape(shape)


@kernels.kernel
def noise_kernel(state, inputs, outputs, h):
    """A noise source: writes ``normal(seed_i, stream, i, k)`` for each batch element ``i`` into ``outputs[0]``,
    then advances ``k``.  ``state = (seed, stream, k)``: ``(n,)`` uint64 seeds, ``(1,)`` uint64 stream, ``(1,)``
    int64 step counter (updated in place)."""
    seed, stream, counter = state
    out = outputs[0]
    k = counter[0]
    for i in range(out.size):
        out[i] = normal_scalar(seed[i], stream[0], i, k)
    counter[0] = k + 1
