"""Bounded nonlinear least squares with standard errors and confidence intervals.

:func:`fit` minimises ``sum r_i(theta)^2`` over the named parameters ``theta`` with
``scipy.optimize.least_squares`` (trust-region reflective, so bounds hold at every evaluation).  The
residual function is *batched*: it takes ``{name: (m,) array}``, m parameter sets at once, and returns
``(m, n)`` residuals, so a model that simulates a batch (a block, DESIGN 2) computes the p + 1 sets of a
forward-difference Jacobian in one run.

Scaling.  The optimiser works on ``z = theta / s`` with ``s`` the parameter's typical magnitude (the
start value, else the width of its bounds, else 1), so every variable is of order one and ``x_scale`` is 1.
The Jacobian is taken by forward differences with the step ``diff_step * max(|z|, 1)`` in ``z`` (backward
where the forward step would leave the bounds); ``diff_step`` = 1e-6 rather than sqrt(eps) because a
simulated residual carries rounding noise well above machine precision.

Uncertainty, from the Jacobian J (n x p, in the parameters' units) at the optimum::

    s^2  = SSR / (n - p)                      residual variance, SSR = sum r_i^2
    cov  = s^2 (J^T J)^-1                     asymptotic covariance of the estimates
    se_j = sqrt(cov_jj),  CI95_j = theta_j -+ t_{0.975, n-p} se_j

valid for independent residuals of equal variance near a well-determined optimum (not at a bound).
``(J^T J)^-1`` is taken through the SVD; a parameter in a direction of zero singular value has an infinite
standard error (not identifiable from these data).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

Residuals = Callable[[dict[str, np.ndarray]], np.ndarray]


@dataclass
class FitResult:
    """Estimates, their standard errors and 95 % confidence intervals, and how the fit went."""

    names: tuple[str, ...]
    estimate: np.ndarray        # (p,)
    stderr: np.ndarray          # (p,)
    ci95: np.ndarray            # (p, 2)
    correlation: np.ndarray     # (p, p)
    residual_rms: float         # sqrt(SSR / n), the residual's unit
    n_residuals: int
    evaluations: int            # residual vectors computed (parameter sets evaluated)
    calls: int                  # calls of the residual function (each evaluates a batch of sets)
    success: bool
    message: str

    @property
    def values(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.names, self.estimate)}

    def as_dict(self) -> dict:
        """The JSON form: ``{"parameters": {name: {"value", "stderr", "ci95"}}, "residual_rms", ...}``."""
        return {
            "parameters": {n: {"value": float(v), "stderr": float(se), "ci95": [float(lo), float(hi)]}
                           for n, v, se, (lo, hi) in zip(self.names, self.estimate, self.stderr, self.ci95)},
            "correlation": {"names": list(self.names), "matrix": self.correlation.tolist()},
            "residual_rms": self.residual_rms, "n_residuals": self.n_residuals, "evaluations": self.evaluations,
            "calls": self.calls, "success": self.success, "message": self.message,
        }


def fit(residuals: Residuals, start: Mapping[str, float], bounds: Mapping[str, tuple[float, float]] | None = None,
        diff_step: float = 1e-6, ftol: float = 1e-10, xtol: float = 1e-10, max_evaluations: int = 2000) -> FitResult:
    """Least-squares estimates of the parameters ``start`` (name -> start value) within ``bounds``
    (name -> (lo, hi), default unbounded); ``residuals`` as in the module docstring.

    ``max_evaluations`` caps the optimiser's residual evaluations (each Jacobian counts as one).
    """
    names = tuple(start)
    if not names:
        raise ValueError("fit: no parameter to fit")
    bounds = dict(bounds or {})
    unknown = sorted(set(bounds) - set(names))
    if unknown:
        raise ValueError(f"fit: bounds for unknown parameter(s) {', '.join(unknown)}; fitted: {', '.join(names)}")
    x0 = np.array([float(start[n]) for n in names])
    lo = np.array([float(bounds.get(n, (-np.inf, np.inf))[0]) for n in names])
    hi = np.array([float(bounds.get(n, (-np.inf, np.inf))[1]) for n in names])
    if np.any(~np.isfinite(x0)) or np.any(x0 < lo) or np.any(x0 > hi):
        bad = [f"{n} = {v} (bounds [{a}, {b}])" for n, v, a, b in zip(names, x0, lo, hi) if not a <= v <= b]
        raise ValueError(f"fit: start outside the bounds: {', '.join(bad)}")
    width = hi - lo
    scale = np.where(x0 != 0.0, np.abs(x0), np.where(np.isfinite(width) & (width > 0), width, 1.0))
    counter = {"evaluations": 0, "calls": 0}
    cache: dict = {}

    def evaluate(z_sets: np.ndarray) -> np.ndarray:
        x = z_sets * scale
        r = np.asarray(residuals({n: x[:, j] for j, n in enumerate(names)}), dtype=float)
        if r.ndim != 2 or r.shape[0] != len(z_sets):
            raise ValueError(f"fit: residuals returned shape {r.shape}; expected ({len(z_sets)}, n)")
        counter["evaluations"] += len(z_sets)
        counter["calls"] += 1
        return r

    def fun(z):
        r = evaluate(z[None, :])[0]
        cache["z"], cache["r"] = z.copy(), r
        return r

    zlo, zhi = lo / scale, hi / scale

    def jac(z):
        steps = diff_step * np.maximum(np.abs(z), 1.0)
        steps = np.where(z + steps > zhi, -steps, steps)
        sets = z[None, :] + np.diag(steps)
        have = "z" in cache and np.array_equal(cache["z"], z)
        r = evaluate(sets if have else np.vstack([z[None, :], sets]))
        base = cache["r"] if have else r[0]
        return ((r[-len(z):] - base) / steps[:, None]).T

    res = optimize.least_squares(fun, x0 / scale, jac=jac, bounds=(zlo, zhi), x_scale=1.0, method="trf",
                                 ftol=ftol, xtol=xtol, gtol=1e-12, max_nfev=max_evaluations)
    estimate = res.x * scale
    r = res.fun
    n, p = r.size, len(names)
    ssr = float(r @ r)
    # in the scaled variables z (columns of comparable size, so the SVD's null test means something), then theta = s z
    cov = _covariance(res.jac, ssr / max(n - p, 1)) * np.outer(scale, scale)
    stderr = np.sqrt(np.diag(cov))
    half = stats.t.ppf(0.975, max(n - p, 1)) * stderr
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(stderr, stderr)
    return FitResult(names=names, estimate=estimate, stderr=stderr,
                     ci95=np.column_stack([estimate - half, estimate + half]), correlation=corr,
                     residual_rms=float(np.sqrt(ssr / n)), n_residuals=n, evaluations=counter["evaluations"],
                     calls=counter["calls"], success=bool(res.success), message=str(res.message))


def _covariance(J: np.ndarray, s2: float) -> np.ndarray:
    """``s2 (J^T J)^-1`` through the SVD of ``J``; a parameter with a component along a direction of (numerically)
    zero singular value gets an infinite variance and no covariances (nan)."""
    _, sv, vt = np.linalg.svd(J, full_matrices=False)
    null = sv <= (sv[0] if sv.size else 0.0) * max(J.shape) * np.finfo(float).eps
    cov = (vt[~null].T / sv[~null] ** 2) @ vt[~null] * s2
    lost = np.any(np.abs(vt[null]) > 1e-9, axis=0)
    cov[lost, :] = cov[:, lost] = np.nan
    cov[lost, lost] = np.inf
    return cov
