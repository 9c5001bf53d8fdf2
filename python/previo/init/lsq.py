"""The bearing refinement's (robust.py) nonlinear least squares and the chi-square quantile of its outlier
gate, in numpy: scipy.optimize.least_squares' trust-region reflective method as it runs without bounds
(tr_solver "exact", x_scale "jac", a 2-point Jacobian, the linear or the Cauchy loss) and
scipy.special.chdtri for an even number of degrees of freedom. Importing scipy.optimize for them took
0.25-0.35 s of CPU, a tenth of a 30 s run's budget at ten times real time
(docs/measurements/frontend_speed.md)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

_EPS = np.finfo(float).eps


@dataclass
class LsqResult:
    x: np.ndarray
    cost: float  # 0.5 sum rho(r^2) (scipy's cost)
    success: bool  # a tolerance was reached, not the evaluation limit
    nfev: int  # evaluations of fun outside the Jacobian (as scipy counts them)


def jacobian_2point(fun: Callable[[np.ndarray], np.ndarray], x: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Forward differences with scipy's relative step: sqrt(eps) sign(x_i) max(1, |x_i|) (sign(0) = 1)."""
    h = math.sqrt(_EPS) * np.where(x >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(x))
    J = np.empty((len(r), len(x)))
    for i in range(len(x)):
        xi = x.copy()
        xi[i] += h[i]
        J[:, i] = (fun(xi) - r) / (xi[i] - x[i])
    return J


def _trust_region_step(uf: np.ndarray, s: np.ndarray, V: np.ndarray, m: int, radius: float,
                       alpha: float) -> tuple[np.ndarray, float]:
    """min |J p + f| subject to |p| <= radius from the SVD J = U diag(s) V^T (uf = U^T f): the Gauss-Newton
    step when it fits, else More's iteration on the Levenberg-Marquardt parameter alpha (10 at most,
    |p| within 1 % of the radius), as scipy's solve_lsq_trust_region."""
    n = len(s)
    suf = s * uf

    def phi(a: float) -> tuple[float, float]:
        den = s * s + a
        p_norm = float(np.linalg.norm(suf / den))
        return p_norm - radius, -float(np.sum(suf * suf / den**3)) / p_norm

    full_rank = m >= n and s[-1] > _EPS * m * s[0]
    if full_rank:
        p = -V @ (uf / s)
        if np.linalg.norm(p) <= radius:
            return p, 0.0
    upper = float(np.linalg.norm(suf)) / radius
    lower = -phi(0.0)[0] / phi(0.0)[1] if full_rank else 0.0
    if alpha == 0.0 and not full_rank:
        alpha = max(0.001 * upper, math.sqrt(lower * upper))
    for _ in range(10):
        if alpha < lower or alpha > upper:
            alpha = max(0.001 * upper, math.sqrt(lower * upper))
        f, fp = phi(alpha)
        if f < 0:
            upper = alpha
        ratio = f / fp
        lower = max(lower, alpha - ratio)
        alpha -= (f + radius) * ratio / radius
        if abs(f) < 0.01 * radius:
            break
    p = -V @ (suf / (s * s + alpha))
    return p * (radius / np.linalg.norm(p)), alpha


def least_squares(fun: Callable[[np.ndarray], np.ndarray], x0, loss: str = "linear", f_scale: float = 1.0,
                  max_nfev: int = 100, tol: float = 1e-8) -> LsqResult:
    """min_x 0.5 sum rho(r_i(x)^2), rho(z) = z ("linear") or f^2 ln(1 + z / f^2) ("cauchy", f = f_scale),
    by scipy.optimize.least_squares' unbounded trust-region method with x_scale="jac" and ftol = xtol =
    gtol = tol (the robust loss by Triggs' scaling of J and r; the radius from |x0| in scaled units)."""
    if loss not in ("linear", "cauchy"):
        raise ValueError(f"least_squares: loss must be 'linear' or 'cauchy', got {loss!r}")
    f2 = float(f_scale) ** 2

    def cost_of(r: np.ndarray) -> float:
        return 0.5 * float(r @ r) if loss == "linear" else 0.5 * f2 * float(np.log1p(r * r / f2).sum())

    def scaled(J: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """J and r scaled for the loss (scipy's scale_for_robust_loss_function)."""
        if loss == "linear":
            return J, r
        t = 1.0 + r * r / f2
        js = np.sqrt(np.maximum(1.0 / t - 2.0 * r * r / (f2 * t * t), _EPS))
        return J * js[:, None], r / (t * js)

    x = np.asarray(x0, float).copy()
    r = fun(x)
    nfev = 1
    cost = cost_of(r)
    J, f = scaled(jacobian_2point(fun, x, r), r)
    g = J.T @ f
    scale_inv = np.sqrt(np.sum(J * J, axis=0))
    scale_inv[scale_inv == 0] = 1.0
    radius = float(np.linalg.norm(x * scale_inv)) or 1.0
    alpha, status = 0.0, 0
    while True:
        if np.abs(g).max() < tol:
            status = 1
        if status or nfev == max_nfev:
            break
        d = 1.0 / scale_inv
        J_h, g_h = J * d, d * g
        U, s, Vt = np.linalg.svd(J_h, full_matrices=False)
        V, uf = Vt.T, U.T @ f
        reduction = -1.0
        while reduction <= 0 and nfev < max_nfev:
            step_h, alpha = _trust_region_step(uf, s, V, len(f), radius, alpha)
            Js = J_h @ step_h
            predicted = -(0.5 * float(Js @ Js) + float(step_h @ g_h))
            step = d * step_h
            r_new = fun(x + step)
            nfev += 1
            h_norm = float(np.linalg.norm(step_h))
            if not np.all(np.isfinite(r_new)):
                radius = 0.25 * h_norm
                continue
            cost_new = cost_of(r_new)
            reduction = cost - cost_new
            ratio = reduction / predicted if predicted > 0 else (1.0 if predicted == reduction == 0 else 0.0)
            new_radius = 0.25 * h_norm if ratio < 0.25 else (2.0 * radius if ratio > 0.75 and h_norm > 0.95 * radius
                                                             else radius)
            small_drop = reduction < tol * cost and ratio > 0.25
            small_step = np.linalg.norm(step) < tol * (tol + np.linalg.norm(x))
            if small_drop or small_step:
                status = 2 if small_drop else 3
                break
            alpha *= radius / new_radius
            radius = new_radius
        if reduction > 0:
            x, r, cost = x + step, r_new, cost_new
            if status:
                break  # (scipy evaluates the Jacobian here once more; x does not change)
            J, f = scaled(jacobian_2point(fun, x, r), r)
            g = J.T @ f
            scale_inv = np.maximum(np.sqrt(np.sum(J * J, axis=0)), scale_inv)
    return LsqResult(x, cost, status > 0, nfev)


def chi2_quantile_even(k: int, p: float) -> float:
    """The p quantile of chi^2 with an even number k of degrees of freedom: the x with
    exp(-x/2) sum_{i < k/2} (x/2)^i / i! = 1 - p (its survival function in closed form), by bisection to
    double precision."""
    if k <= 0 or k % 2 or not 0.0 < p < 1.0:
        raise ValueError(f"chi2_quantile_even: k must be even and positive and 0 < p < 1, got k={k}, p={p}")
    target = math.log1p(-p)

    def log_sf(x: float) -> float:
        y = 0.5 * x
        if y <= 0:
            return 0.0
        terms = [i * math.log(y) - math.lgamma(i + 1) for i in range(k // 2)]
        m = max(terms)
        return -y + m + math.log(sum(math.exp(t - m) for t in terms))

    lo, hi = 0.0, float(k)
    while log_sf(hi) > target:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if log_sf(mid) > target else (lo, mid)
    return 0.5 * (lo + hi)
