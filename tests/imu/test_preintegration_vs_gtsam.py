"""previo.PreintegratedImu against gtsam 4.3.0's PreintegratedImuMeasurementsManifold (the Forster
variant), integration covariance zero, on random sequences with varying dt and rates up to 10 rad/s."""

import gtsam
import numpy as np
import pytest

import previo
from previo.geometry import so3_log

SG, SA = 1.6968e-4, 2.0e-3  # EuRoC ADIS16448 densities
G = 9.81


def random_sequence(rng, n):
    acc = rng.normal(scale=3.0, size=(n, 3)) + [0.0, 0.0, G]
    axis = rng.normal(size=(n, 3))
    gyro = axis / np.linalg.norm(axis, axis=1, keepdims=True) * rng.uniform(0.0, 10.0, (n, 1))
    dt = rng.uniform(0.001, 0.01, n)
    return acc, gyro, dt


def gtsam_params():
    p = gtsam.PreintegrationParams.MakeSharedU(G)
    p.setGyroscopeCovariance(SG**2 * np.eye(3))
    p.setAccelerometerCovariance(SA**2 * np.eye(3))
    p.setIntegrationCovariance(np.zeros((3, 3)))
    return p


def both(seed, n=400):
    rng = np.random.default_rng(seed)
    acc, gyro, dt = random_sequence(rng, n)
    ba, bg = rng.normal(scale=0.1, size=3), rng.normal(scale=0.02, size=3)
    ref = gtsam.PreintegratedImuMeasurementsManifold(gtsam_params(), gtsam.imuBias.ConstantBias(ba, bg))
    for k in range(n):
        ref.integrateMeasurement(acc[k], gyro[k], dt[k])
    ours = previo.PreintegratedImu(previo.ImuParams(SG, SA, 1e-5, 1e-3, gravity=G), ba, bg)
    ours.integrate_batch(acc, gyro, dt)
    return rng, ba, bg, ref, ours


def rel(a, b):
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) / max(np.linalg.norm(b), 1e-300)


def gtsam_predict(ref, R, p, v, ba, bg):
    x = ref.predict(gtsam.NavState(gtsam.Rot3(R), p, v), gtsam.imuBias.ConstantBias(ba, bg))
    return x.attitude().matrix(), x.position(), x.velocity()


@pytest.mark.parametrize("seed", range(5))
def test_deltas_agree(seed):
    _, _, _, ref, ours = both(seed)
    assert abs(ours.delta_t - ref.deltaTij()) < 1e-12
    assert rel(ours.delta_R, ref.deltaRij().matrix()) < 1e-9
    assert rel(ours.delta_v, ref.deltaVij()) < 1e-9
    assert rel(ours.delta_p, ref.deltaPij()) < 1e-9


@pytest.mark.parametrize("seed", range(5))
def test_covariance_agrees_after_frame_change(seed):
    # gtsam's manifold covariance is in NavState-local coordinates: position and velocity errors
    # rotated by Delta R^T. C_forster = T C_gtsam T^T, T = diag(I, dR, dR) (docs/preintegration.md).
    _, _, _, ref, ours = both(seed)
    T = np.eye(9)
    T[3:6, 3:6] = T[6:9, 6:9] = ours.delta_R
    assert rel(ours.covariance, T @ ref.preintMeasCov() @ T.T) < 1e-6


@pytest.mark.parametrize("seed", range(5))
def test_bias_jacobians_agree(seed):
    # gtsam's Python API hides its bias Jacobians, but its predict() applies eq. (36): the velocity and
    # position are exactly linear in the bias offset and the rotation is dR Exp(J db_g), so differences
    # of predictions recover its Jacobians without truncation error.
    _, ba, bg, ref, ours = both(seed)
    R0, p0, v0 = np.eye(3), np.zeros(3), np.zeros(3)
    base = gtsam_predict(ref, R0, p0, v0, ba, bg)
    J = np.zeros((9, 6))
    h = 1e-3
    for k in range(6):
        d = np.zeros(6)
        d[k] = h
        R, p, v = gtsam_predict(ref, R0, p0, v0, ba + d[:3], bg + d[3:])
        J[0:3, k] = so3_log(base[0].T @ R) / h
        J[3:6, k] = (p - base[1]) / h
        J[6:9, k] = (v - base[2]) / h
    ours_J = ours.bias_jacobian
    for rows in (slice(0, 3), slice(3, 6), slice(6, 9)):
        nonzero = np.abs(J[rows]).max() > 0
        assert rel(ours_J[rows], J[rows]) < 1e-9 if nonzero else np.abs(ours_J[rows]).max() == 0


@pytest.mark.parametrize("seed", range(5))
def test_prediction_agrees_at_other_biases(seed):
    rng, ba, bg, ref, ours = both(seed)
    R = previo.geometry.so3_exp(rng.normal(size=3))
    p, v = rng.normal(size=3), rng.normal(size=3)
    for scale in (0.0, 0.05, 0.2):
        ba2, bg2 = ba + scale * rng.normal(size=3), bg + scale * 0.1 * rng.normal(size=3)
        Rg, pg, vg = gtsam_predict(ref, R, p, v, ba2, bg2)
        Ro, po, vo = ours.predict(R, p, v, ba2, bg2)
        assert rel(Ro, Rg) < 1e-9 and rel(po, pg) < 1e-9 and rel(vo, vg) < 1e-9
