"""Counter-based Gaussian noise (mr_estimation.noise): a pure function of its counters, standard normal, independent
across streams, batch elements, steps and seeds, and bit-identical between numpy and the numba kernel path."""

import numpy as np
import pytest
from scipy import stats

from mr_core import kernels
from mr_estimation import noise

N = 100_000


def test_pure_function_of_the_counters():
    """No state: the same counters give the same value, in any order, batch layout or broadcast."""
    k = np.arange(50)
    first = noise.normal(3, 1, 7, k)
    again = noise.normal(3, 1, 7, k[::-1])[::-1]
    assert np.array_equal(first, again)
    assert np.array_equal(first, [noise.normal(3, 1, 7, int(j)) for j in k])
    grid = noise.normal(np.array([[3], [4]]), 1, np.arange(5), 9)  # (2, 5) broadcast
    assert grid.shape == (2, 5)
    assert grid[1, 2] == noise.normal(4, 1, 2, 9) and grid[0, 4] == noise.normal(3, 1, 4, 9)
    assert noise.normal(3.0, 1.0, 7.0, 4.0) == noise.normal(3, 1, 7, 4)  # integral floats (parameters) as ints
    assert noise.normal(np.uint64(2**63), 0, 0, 2**40).dtype == np.float64
    assert np.all(np.isfinite(noise.normal(np.arange(1000), 5, 2**31, 2**33)))


@pytest.mark.parametrize("bad", [-1, 2.5, "x"])
def test_counters_must_be_non_negative_integers(bad):
    with pytest.raises(ValueError, match="non-negative integers"):
        noise.normal(bad, 0, 0, 0)


@pytest.mark.skipif(not kernels.ENABLED, reason="numba is not importable or MRS_NUMBA=0")
def test_numpy_equals_numba_bit_for_bit():
    """100k samples (and more at large counters) of noise_kernel, compiled by numba on scalars, == numpy's."""
    n, steps = 1000, 100
    seed = (np.arange(n, dtype=np.uint64) * np.uint64(2654435761)) % np.uint64(2**32)
    fn = noise.noise_kernel.compiled
    for stream, k0 in ((0, 0), (3, 2**40), (2**63 + 5, 2**62)):
        state = (seed, np.array([stream], dtype=np.uint64), np.array([k0], dtype=np.int64))
        got = np.empty((steps, n))
        for j in range(steps):
            fn(state, (), (got[j],), 0.0)
        assert state[2][0] == k0 + steps
        want = noise.normal(seed[None, :], np.uint64(stream), np.arange(n)[None, :], k0 + np.arange(steps)[:, None])
        assert np.array_equal(got, want), f"stream {stream}: {np.sum(got != want)} samples differ"


def test_log_accuracy():
    """ln(v 2^-53) from + - * / only: within 1e-15 relative of numpy.log over the whole range of v."""
    rng = np.random.default_rng(1)
    v = np.concatenate([rng.integers(1, 2**53, N, dtype=np.uint64),
                        np.uint64(2) ** rng.integers(0, 53, 1000, dtype=np.uint64),  # powers of two, exact exponents
                        np.array([1, 2, 3, 2**26 + 1, 2**52 - 1, 2**52, 2**53 - 2, 2**53 - 1, 2**53], dtype=np.uint64)])
    got = noise.log_u53(v)
    ref = np.log(v.astype(float) * 2.0**-53)
    assert got[-1] == 0.0 and got[-9] == pytest.approx(-53 * np.log(2.0), rel=1e-15)
    nonzero = ref != 0.0
    assert np.max(np.abs(got - ref)[nonzero] / np.abs(ref[nonzero])) < 1e-15


def test_cosine_accuracy():
    """cos(2 pi w 2^-53) from + - * / only: within one ulp of numpy.cos on the same reduced argument, and within
    2e-15 of numpy.cos(2 pi u) (whose argument 2 pi u is itself rounded)."""
    w = np.concatenate([np.random.default_rng(2).integers(0, 2**53, N, dtype=np.uint64),
                        np.array([0, 2**50, 2**51, 3 * 2**51, 2**52, 2**53 - 1], dtype=np.uint64)])
    got = noise.cos_turn53(w)
    t = (w + np.uint64(2**50)) & np.uint64(2**53 - 1)
    q = t >> np.uint64(51)
    phi = ((t & np.uint64(2**51 - 1)).astype(float) - 2.0**50) * (2.0 * np.pi * 2.0**-53)
    assert np.max(np.abs(phi)) <= np.pi / 4
    reduced = np.select([q == 0, q == 1, q == 2, q == 3], [np.cos(phi), -np.sin(phi), -np.cos(phi), np.sin(phi)])
    assert np.max(np.abs(got - reduced)) <= 2.3e-16
    assert np.max(np.abs(got - np.cos(2.0 * np.pi * (w.astype(float) * 2.0**-53)))) < 2e-15
    assert got[-6] == 1.0 and got[-2] == -1.0  # w = 0: cos 0; w = 2^52 (half a turn): cos pi
    assert abs(got[-4]) < 1e-16 and abs(got[-3]) < 1e-16  # a quarter and three quarters of a turn


def test_standard_normal():
    """Mean 0, variance 1, skewness 0, kurtosis 3, and a KS test against the normal, over 200k samples."""
    z = noise.normal(12345, 0, np.arange(2000)[:, None], np.arange(100)[None, :]).ravel()
    m = z.size
    assert abs(z.mean()) < 4.5 / np.sqrt(m)
    assert abs(z.var() - 1.0) < 4.5 * np.sqrt(2.0 / m)
    assert abs(stats.skew(z)) < 4.5 * np.sqrt(6.0 / m)
    assert abs(stats.kurtosis(z)) < 4.5 * np.sqrt(24.0 / m)
    assert stats.kstest(z, "norm").pvalue > 1e-3
    # Box-Muller's radius is bounded by the smallest uniform, 2^-53: |z| <= sqrt(106 ln 2)
    assert np.max(np.abs(z)) <= np.sqrt(-2.0 * np.log(2.0**-53))
    tails = np.mean(np.abs(z) > 3.0)
    assert abs(tails - 2 * stats.norm.sf(3.0)) < 4.5 * np.sqrt(2 * stats.norm.sf(3.0) / m)


@pytest.mark.parametrize("other", ["stream", "index", "step", "seed"])
def test_independent_across_counters(other):
    """Samples one counter apart (and a counter far apart) are uncorrelated, and so are their squares."""
    idx = np.arange(N)
    base = dict(seed=7, stream=0, index=idx, k=5)
    a = noise.normal(**base)
    tol = 4.5 / np.sqrt(N)
    key = {"stream": "stream", "index": "index", "step": "k", "seed": "seed"}[other]
    for delta in (1, 2, 1000):
        shifted = dict(base)
        if key == "index":  # neighbours in the batch: element i against i + delta
            a, b = noise.normal(7, 0, idx[:-delta], 5), noise.normal(7, 0, idx[delta:], 5)
        else:
            shifted[key] = base[key] + delta
            b = noise.normal(**shifted)
        assert abs(np.corrcoef(a, b)[0, 1]) < tol, (other, delta)
        assert abs(np.corrcoef(a**2, b**2)[0, 1]) < tol, (other, delta)


def test_step_sequence_is_white():
    """Along the step counter of one element: autocorrelation ~0 at every lag, a flat periodogram."""
    z = noise.normal(1, 2, 3, np.arange(2**16))
    r = np.array([np.mean(z[:-lag] * z[lag:]) for lag in range(1, 65)])
    assert np.max(np.abs(r)) < 4.5 / np.sqrt(z.size)
    spec = np.abs(np.fft.rfft(z)) ** 2 / z.size
    bands = spec[1:1 + 64 * 512].reshape(64, 512).mean(axis=1)  # 64 bands of 512 bins each: mean 1, std 1/sqrt(512)
    assert np.max(np.abs(bands - 1.0)) < 4.5 / np.sqrt(512)
