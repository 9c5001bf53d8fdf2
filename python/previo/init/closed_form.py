"""Martinelli's closed form (IROS 2013, eqs. 13-17) in Python: gravity, velocity and features in the body
frame of the first camera time from a short window of IMU samples and bearings. The C++ core
(cpp/include/previo/init/closed_form.h) finds every stationary point of min |Xi X - S|^2 s.t. |G| = g;
this module adds the gyro-bias loop that re-preintegrates at the refined bias (docs/martinelli.md).
"""

from __future__ import annotations

import numpy as np

from previo._core import (
    ClosedFormResult,
    InitWindow,
    init_resolvability,
    init_solve_closed_form,
)
from previo.init.window import camera_transform, window_from_measurements


def solve_window(window: InitWindow, calibration=None, gravity: float = 9.81, estimate_acc_bias: bool = False,
                 refine_gyro_bias: bool = False, max_iterations: int = 20,
                 null_tolerance: float = 1e-9) -> ClosedFormResult:
    """Closed form on a prebuilt window. Raises ValueError naming the failed condition (malformed window,
    or not resolvable: the reason of Theorem 3)."""
    R_BC, t_BC = camera_transform(calibration)
    return init_solve_closed_form(window, R_BC, t_BC, gravity, estimate_acc_bias, refine_gyro_bias, max_iterations,
                                  null_tolerance)


def closed_form(imu, frame_t_ns, bearings, calibration=None, gravity: float = 9.81, estimate_acc_bias: bool = False,
                refine_gyro_bias: bool = False, bias_acc=None, bias_gyro=None,
                null_tolerance: float = 1e-9) -> ClosedFormResult:
    """Closed form from raw measurements (see window_from_measurements for the arguments).

    refine_gyro_bias: the gyro bias minimizing the closed form's cost, with the window preintegrated again
    at every trial bias (exact, any window size): c(b_g) = |Xi X - S|^2 of the best admissible solution,
    minimized by BFGS from bias_gyro (scipy; numerical gradient). The result is the closed form at that
    bias. (solve_window(..., refine_gyro_bias=True) is the first-order alternative: Gauss-Newton in C++ with
    the preintegration's bias Jacobians, without re-preintegration.)"""
    bg0 = np.zeros(3) if bias_gyro is None else np.asarray(bias_gyro, float)

    def solve(bg):
        w = window_from_measurements(imu, frame_t_ns, bearings, gravity, bias_acc, bg)
        return solve_window(w, calibration, gravity, estimate_acc_bias, False, null_tolerance=null_tolerance)

    res = solve(bg0)
    if not refine_gyro_bias or not res.solutions:
        return res
    from scipy.optimize import minimize

    def cost(bg):
        try:
            sols = solve(bg).solutions
        except ValueError:
            return np.inf
        return min(s.cost for s in sols) if sols else np.inf

    scale = max(cost(bg0), 1e-300)
    opt = minimize(lambda b: cost(b) / scale, bg0, method="BFGS", options={"gtol": 1e-10, "eps": 1e-7})
    return solve(opt.x) if np.isfinite(opt.fun) and opt.fun <= 1.0 else res


def resolvability(window: InitWindow, calibration=None, acc_bias: bool = False, rel_tol: float = 1e-9):
    """Null-space dimension of Xi and the case of Theorem 3 ('unique', 'two', 'infinite') with the reason:
    a previo._core.Resolvability (nullity, count, reason, singular_values, null_space, gravity_component)."""
    R_BC, t_BC = camera_transform(calibration)
    return init_resolvability(window, R_BC, t_BC, acc_bias, rel_tol)
