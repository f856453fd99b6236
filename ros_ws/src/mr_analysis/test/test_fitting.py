"""mr_analysis.fitting on a problem with a known answer: y = a exp(-b t) + c with Gaussian noise.

The estimates' standard errors must be what the estimator's spread really is, and the 95 % intervals must
cover the truth about 95 % of the time (200 noise seeds: a binomial 95 % band of [0.91, 0.98]).
"""

import numpy as np
import pytest

from mr_analysis.fitting import fit

TRUTH = {"a": 2.0, "b": 1.5, "c": 0.3}
T = np.linspace(0.0, 4.0, 200)
SIGMA = 0.05


def exponential(y):
    def residuals(p):
        return p["a"][:, None] * np.exp(-p["b"][:, None] * T) + p["c"][:, None] - y
    return residuals


def data(seed):
    rng = np.random.default_rng(seed)
    return TRUTH["a"] * np.exp(-TRUTH["b"] * T) + TRUTH["c"] + rng.normal(0.0, SIGMA, T.size)


START = {"a": 1.0, "b": 0.5, "c": 0.0}
BOUNDS = {"a": (0.0, 10.0), "b": (0.01, 10.0), "c": (-1.0, 1.0)}


def test_exact_data_give_the_truth():
    y = TRUTH["a"] * np.exp(-TRUTH["b"] * T) + TRUTH["c"]
    r = fit(exponential(y), START, BOUNDS)
    assert r.success
    for n, v in TRUTH.items():
        assert r.values[n] == pytest.approx(v, rel=1e-8)
    assert r.residual_rms < 1e-9
    assert r.n_residuals == T.size and r.evaluations >= r.calls > 1


def test_standard_errors_and_coverage_over_seeds():
    fits = [fit(exponential(data(seed)), START, BOUNDS) for seed in range(200)]
    est = np.array([f.estimate for f in fits])
    se = np.array([f.stderr for f in fits])
    truth = np.array(list(TRUTH.values()))
    # the reported standard error is the estimator's spread (within the sampling error of 200 seeds, ~10 %)
    np.testing.assert_allclose(est.std(axis=0), se.mean(axis=0), rtol=0.15)
    ci = np.array([f.ci95 for f in fits])
    covered = ((ci[:, :, 0] <= truth) & (truth <= ci[:, :, 1])).mean(axis=0)
    assert np.all((covered >= 0.91) & (covered <= 0.98)), covered
    # the residual RMS estimates the noise, s^2 = SSR / (n - p)
    rms = np.array([f.residual_rms for f in fits])
    assert rms.mean() == pytest.approx(SIGMA * np.sqrt((T.size - 3) / T.size), rel=0.02)


def test_dict_form_is_json_ready():
    import json

    d = fit(exponential(data(0)), START, BOUNDS).as_dict()
    assert set(d["parameters"]) == set(TRUTH)
    assert set(d["parameters"]["a"]) == {"value", "stderr", "ci95"}
    lo, hi = d["parameters"]["b"]["ci95"]
    assert lo < d["parameters"]["b"]["value"] < hi
    json.dumps(d)


def test_bounds_hold_at_every_evaluation():
    seen = []

    def residuals(p):
        seen.append(p["b"].copy())
        return exponential(data(1))(p)

    r = fit(residuals, {**START, "b": 0.5}, {**BOUNDS, "b": (0.2, 1.0)})
    assert np.all(np.concatenate(seen) >= 0.2) and np.all(np.concatenate(seen) <= 1.0)
    assert r.values["b"] == pytest.approx(1.0)  # the truth, 1.5, lies beyond the bound


def test_a_parameter_the_data_do_not_see_has_an_infinite_error():
    def residuals(p):  # d does not enter the model
        return exponential(data(2))(p) + 0.0 * p["d"][:, None]

    r = fit(residuals, {**START, "d": 1.0})
    assert np.isinf(r.stderr[r.names.index("d")])
    assert np.all(np.isfinite(r.stderr[:3]))


@pytest.mark.parametrize("start, bounds, match", [
    ({}, None, "no parameter"),
    ({"a": 20.0}, {"a": (0.0, 10.0)}, "outside the bounds"),
    ({"a": 1.0}, {"z": (0.0, 1.0)}, "unknown parameter"),
])
def test_bad_input_is_refused_by_name(start, bounds, match):
    with pytest.raises(ValueError, match=match):
        fit(exponential(data(0)), start, bounds)
