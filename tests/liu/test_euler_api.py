"""Python API of the Euler-angle preintegration and the naive factor (previo.liu): agreement with the
manifold preintegration, gimbal-lock errors, bad input."""

import numpy as np
import previo
import pytest
from previo._core import KeyframeState, PriorFactor, Problem, solve
from previo.geometry import so3_exp
from previo.liu import (
    EulerImuFactor,
    EulerPreintegratedImu,
    GimbalLockError,
    NaiveImuFactor,
    add_naive_imu_chain,
    euler_rate_matrix,
    euler_rate_matrix_inverse,
    euler_to_rotation,
    rotation_to_euler,
)

PARAMS = previo.ImuParams(1.7e-4, 2.0e-3, 1.9e-5, 3.0e-3)


def samples(n, seed=0):
    r = np.random.default_rng(seed)
    return r.normal(0, 2, (n, 3)) + [0, 0, 9.81], r.normal(0, 1, (n, 3)), np.full(n, 0.005)


def test_euler_conventions():
    A = np.array([0.3, -0.4, 2.0])
    R = euler_to_rotation(A)
    np.testing.assert_allclose(rotation_to_euler(R), A, atol=1e-12)
    # R = Rx Ry Rz of frame rotations: first row [cb cg, cb sg, -sb] (Liu A.1)
    cb, sb, cg, sg = np.cos(A[1]), np.sin(A[1]), np.cos(A[2]), np.sin(A[2])
    np.testing.assert_allclose(R[0], [cb * cg, cb * sg, -sb], atol=1e-15)
    np.testing.assert_allclose(euler_rate_matrix_inverse(A) @ euler_rate_matrix(A), np.eye(3), atol=1e-12)
    with pytest.raises(GimbalLockError, match="gimbal lock"):
        euler_rate_matrix_inverse(np.array([0.0, np.pi / 2, 0.0]))


def test_matches_manifold_deltas():
    acc, gyro, dt = samples(50)
    e = EulerPreintegratedImu(PARAMS, bias_acc=np.full(3, 0.05), bias_gyro=np.full(3, 0.01))
    m = previo.PreintegratedImu(PARAMS, bias_acc=np.full(3, 0.05), bias_gyro=np.full(3, 0.01))
    e.integrate_batch(acc, gyro, dt)
    m.integrate_batch(acc, gyro, dt)
    np.testing.assert_allclose(e.delta_R, m.delta_R, atol=1e-12)
    np.testing.assert_allclose(e.delta_p, m.delta_p, atol=1e-12)
    np.testing.assert_allclose(e.delta_v, m.delta_v, atol=1e-12)
    np.testing.assert_allclose(euler_to_rotation(e.delta_A).T, m.delta_R, atol=1e-12)
    assert e.num_samples == 50 and e.delta_t == pytest.approx(0.25)
    assert e.covariance.shape == (9, 9) and e.bias_jacobian.shape == (9, 6)


def test_gimbal_lock_is_reported_and_batch_is_all_or_nothing():
    n = 400  # 90 deg/s about body y for 2 s: beta of Delta A passes +90 deg
    acc, gyro, dt = np.tile([0, 0, 9.81], (n, 1)).astype(float), np.tile([0, np.pi / 2, 0], (n, 1)).astype(float), np.full(n, 0.005)
    e = EulerPreintegratedImu(PARAMS)
    with pytest.raises(GimbalLockError, match="gimbal lock"):
        e.integrate_batch(acc, gyro, dt)
    assert e.num_samples == 0
    assert issubclass(GimbalLockError, ValueError)
    e.integrate_batch(acc[:100], gyro[:100], dt[:100])  # 45 deg: fine
    assert e.delta_A[1] == pytest.approx(np.pi / 4, abs=1e-9)
    x = KeyframeState(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    y = KeyframeState(so3_exp(np.array([0, np.pi / 2, 0])), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(GimbalLockError):
        EulerImuFactor(0, 1, e).evaluate(x, y)


def test_bad_input():
    with pytest.raises(ValueError, match="dt"):
        EulerPreintegratedImu(PARAMS).integrate(np.zeros(3), np.zeros(3), 0.0)
    with pytest.raises(ValueError, match="min_cos_beta"):
        EulerPreintegratedImu(PARAMS, min_cos_beta=1.5)
    with pytest.raises(ValueError, match="shape"):
        EulerPreintegratedImu(PARAMS).integrate_batch(np.zeros((3, 2)), np.zeros((3, 3)), np.full(3, 0.01))
    with pytest.raises(ValueError, match="empty"):
        EulerImuFactor(0, 1, EulerPreintegratedImu(PARAMS))
    with pytest.raises(ValueError, match="dt"):
        NaiveImuFactor(0, 1, np.zeros(3), np.zeros(3), -1.0, PARAMS)
    p = Problem()
    for _ in range(3):
        p.add_keyframe(KeyframeState())
    acc, gyro, dt = samples(3)
    with pytest.raises(ValueError, match="not all in the problem"):
        add_naive_imu_chain(p, 0, acc, gyro, dt, PARAMS)
    dt[1] = np.nan
    with pytest.raises(ValueError, match="sample 1"):
        add_naive_imu_chain(p, 0, acc[:2], gyro[:2], dt[:2], PARAMS)


def test_solver_raises_gimbal_lock_instead_of_an_estimate():
    n = 100  # 45 deg pitch measured; states 90 deg apart: the factor cannot be evaluated there
    e = EulerPreintegratedImu(PARAMS)
    e.integrate_batch(np.tile([0, 0, 9.81], (n, 1)).astype(float), np.tile([0, np.pi / 4, 0], (n, 1)).astype(float),
                      np.full(n, 0.005))
    z = np.zeros(3)
    x0 = KeyframeState(np.eye(3), z, z, z, z)
    x1 = KeyframeState(so3_exp(np.array([0, np.pi / 2, 0])), z, z, z, z)
    p = Problem()
    p.add_keyframe(x0)
    p.add_keyframe(x1)
    p.add_factor(EulerImuFactor(0, 1, e))
    p.add_factor(PriorFactor.pose(0, x0, 1e-3, 1e-3))
    with pytest.raises(GimbalLockError, match="EulerImuFactor"):
        solve(p)


def test_euler_deltas_and_covariance_against_gtsam():
    """gtsam has no Euler preintegration; its manifold one has the same deltas, and its covariance mapped
    to Euler coordinates (Sigma_E = T C T^T, T: [dphi, dp, dv] -> [dp, dv, E^-1 dphi]) must equal ours.
    gtsam's manifold covariance is in NavState-local coordinates (docs/preintegration.md): C = D C_g D^T with
    D = diag(I, dR, dR) gives Forster's frame-i errors."""
    import gtsam  # a test dependency (pyproject.toml, extras test)

    acc, gyro, dt = samples(200, seed=4)
    ba, bg = np.array([0.05, -0.02, 0.03]), np.array([0.01, 0.0, -0.02])
    gp = gtsam.PreintegrationParams.MakeSharedU(PARAMS.gravity)
    gp.setGyroscopeCovariance(PARAMS.gyro_noise_density**2 * np.eye(3))
    gp.setAccelerometerCovariance(PARAMS.accel_noise_density**2 * np.eye(3))
    gp.setIntegrationCovariance(np.zeros((3, 3)))
    ref = gtsam.PreintegratedImuMeasurementsManifold(gp, gtsam.imuBias.ConstantBias(ba, bg))
    for k in range(len(dt)):
        ref.integrateMeasurement(acc[k], gyro[k], dt[k])
    e = EulerPreintegratedImu(PARAMS, bias_acc=ba, bias_gyro=bg)
    e.integrate_batch(acc, gyro, dt)
    dR = ref.deltaRij().matrix()
    np.testing.assert_allclose(euler_to_rotation(e.delta_A).T, dR, atol=1e-9)
    np.testing.assert_allclose(e.delta_v, ref.deltaVij(), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(e.delta_p, ref.deltaPij(), rtol=1e-9, atol=1e-12)
    D = np.eye(9)
    D[3:6, 3:6] = dR
    D[6:9, 6:9] = dR
    C = D @ ref.preintMeasCov() @ D.T
    T = np.zeros((9, 9))
    T[0:3, 3:6] = np.eye(3)
    T[3:6, 6:9] = np.eye(3)
    T[6:9, 0:3] = euler_rate_matrix_inverse(e.delta_A)
    Ce = T @ C @ T.T
    assert np.linalg.norm(e.covariance - Ce) / np.linalg.norm(Ce) < 1e-8
