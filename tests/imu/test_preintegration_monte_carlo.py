"""The propagated covariance matches the empirical covariance of the preintegration errors over 2000
noisy realizations of one motion (Forster eqs. 31-35)."""

import numpy as np
import pytest
from scipy import stats

import previo
from previo.geometry import so3_log

pytestmark = pytest.mark.slow  # the whole module: see the slow marker in pyproject.toml

N_RUNS = 2000


def test_empirical_covariance_matches_propagated():
    rng = np.random.default_rng(0)
    n, dt = 200, 0.005  # 1 s at 200 Hz
    t = np.arange(n) * dt
    gyro = np.c_[1.5 * np.sin(2 * t), 0.8 * np.cos(3 * t), 1.0 + 0.5 * t]
    acc = np.c_[2 * np.cos(t), np.sin(4 * t), 9.81 + 0.5 * np.sin(t)]
    # Densities 10x EuRoC's: errors far above rounding, still in the linear regime.
    sg, sa = 1.7e-3, 2.0e-2
    params = previo.ImuParams(sg, sa, 0.0, 0.0)
    truth = previo.PreintegratedImu(params)
    truth.integrate_batch(acc, gyro, dt)
    cov = truth.covariance

    err = np.empty((N_RUNS, 9))
    pim = previo.PreintegratedImu(params)
    for r in range(N_RUNS):
        pim.reset()
        pim.integrate_batch(acc + rng.normal(scale=sa / np.sqrt(dt), size=(n, 3)),
                            gyro + rng.normal(scale=sg / np.sqrt(dt), size=(n, 3)), dt)
        # errors as defined in eq. (31)-(32): dR~ = dR Exp(dphi), dp~ = dp + d p, dv~ = dv + d v
        err[r, :3] = so3_log(truth.delta_R.T @ pim.delta_R)
        err[r, 3:6] = pim.delta_p - truth.delta_p
        err[r, 6:] = pim.delta_v - truth.delta_v

    # 1) NEES: e^T Sigma^-1 e ~ chi2(9) if Sigma is right. The mean over N runs has std sqrt(18/N);
    #    accept the two-sided 99.9% interval of the chi2(9 N)/N distribution.
    nees = np.einsum("ri,ij,rj->r", err, np.linalg.inv(cov), err)
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], 9 * N_RUNS) / N_RUNS
    assert lo < nees.mean() < hi, (nees.mean(), lo, hi)
    # 2) Whitened empirical covariance ~ I: each entry has std ~1/sqrt(N) (diagonal sqrt(2/N));
    #    5 sigma on the worst of 45 entries.
    L = np.linalg.cholesky(cov)
    white = np.linalg.solve(L, np.linalg.solve(L, np.cov(err.T)).T)
    assert np.abs(white - np.eye(9)).max() < 5 * np.sqrt(2 / N_RUNS), white
    # 3) The errors are zero-mean (bias from nonlinearity is negligible at this noise level).
    mean_white = np.linalg.solve(L, err.mean(axis=0)) * np.sqrt(N_RUNS)
    assert np.abs(mean_white).max() < 4.0
