"""previo.init.lsq, the bearing refinement's least squares in numpy, against what it replaces: scipy's
least_squares (trust-region reflective, x_scale "jac", 2-point Jacobian) and chdtri; and an in-motion
start no longer loads scipy (docs/measurements/frontend_speed.md)."""

import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import previo
from previo.init.lsq import chi2_quantile_even, jacobian_2point, least_squares


def _exp_fit(outliers: bool):
    """Residuals of y = a exp(b t) + c on 60 noisy samples (10 gross outliers if asked) and a start."""
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 3.0, 60)
    y = 2.0 * np.exp(-0.7 * t) + 0.5 + 0.02 * rng.normal(size=t.size)
    if outliers:
        y[rng.choice(t.size, 10, replace=False)] += rng.choice([-1.0, 1.0], 10) * rng.uniform(0.5, 2.0, 10)
    return (lambda x: (x[0] * np.exp(x[1] * t) + x[2] - y) / 0.02), np.array([1.0, -0.1, 0.0])


def test_jacobian_2point_matches_the_analytic_jacobian():
    t = np.linspace(0.0, 3.0, 60)

    def f(x):
        return x[0] * np.exp(x[1] * t) + x[2]

    x = np.array([2.0, -0.7, -0.5])  # a negative component takes a negative step, as scipy's
    J = np.column_stack([np.exp(x[1] * t), x[0] * t * np.exp(x[1] * t), np.ones_like(t)])
    assert np.abs(jacobian_2point(f, x, f(x)) - J).max() < 1e-6


@pytest.mark.parametrize("loss, outliers", [("linear", False), ("cauchy", True)])
def test_least_squares_matches_scipy(loss, outliers):
    """Same minimum as scipy.optimize.least_squares with the refinement's options: x within 1e-6, cost
    within 1e-9 of itself, both converged."""
    from scipy.optimize import least_squares as scipy_least_squares

    fun, x0 = _exp_fit(outliers)
    ours = least_squares(fun, x0, loss=loss, f_scale=2.0, max_nfev=100)
    ref = scipy_least_squares(fun, x0, loss=loss, f_scale=2.0, x_scale="jac", max_nfev=100)
    assert ours.success and ref.success
    assert np.abs(ours.x - ref.x).max() < 1e-6
    assert abs(ours.cost - ref.cost) <= 1e-9 * ref.cost
    assert abs(ours.x[1] + 0.7) < 0.05  # and the fit is the right one (the outliers did not take it)


def test_least_squares_stops_at_the_evaluation_limit():
    fun, x0 = _exp_fit(True)
    r = least_squares(fun, x0, loss="cauchy", f_scale=2.0, max_nfev=3)
    assert not r.success and r.nfev <= 3


def test_least_squares_rejects_an_unknown_loss():
    with pytest.raises(ValueError, match="loss"):
        least_squares(lambda x: x, np.zeros(2), loss="huber")


def test_chi2_quantile_even_matches_chdtri():
    from scipy.special import chdtri

    for k in range(2, 400, 2):
        for p in (1e-3, 0.5, 0.9, 0.999, 0.999999):
            assert abs(chi2_quantile_even(k, p) - chdtri(k, 1.0 - p)) <= 1e-10 * chdtri(k, 1.0 - p)
    with pytest.raises(ValueError):
        chi2_quantile_even(3, 0.5)


def test_an_in_motion_start_does_not_load_scipy():
    probe = ("import sys\n"
             "from previo.init import InitStatus, initialize_in_motion\n"
             "from previo.sim import scenario, simulate\n"
             "d = simulate(scenario('euroc-like', 0, 4.0))\n"
             "r = initialize_in_motion(d.imu, d.tracks, d.calibration, t_start_ns=int(d.imu.t_ns[0] + 2e9),\n"
             "                         min_frames=20, max_frames=20, imu_params=d.calibration.imu)\n"
             "print(r.status is InitStatus.UNIQUE, 'scipy' in sys.modules)\n")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=False,
                       env=dict(os.environ, PYTHONPATH=str(pathlib.Path(previo.__file__).parents[1])))
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["True", "False"]
