"""EKF of Martinelli section VI: Jacobians against central differences on the manifold, exactness on
noise-free data, NIS consistency on the section VI noise, and the global frame of the closed-form start."""

import numpy as np
import previo
import pytest
from previo.geometry.rotations import so3_exp, so3_log
from previo.filter import (
    EkfState,
    MartinelliEkf,
    attitude_error_deg,
    global_frame_state,
    run_ekf,
)
from previo.sim.martinelli_vi import martinelli_vi_run


def _state(nf=3):
    rng = np.random.default_rng(1)
    return EkfState(rng.normal(size=3), rng.normal(size=3), so3_exp(rng.normal(size=3)), 2.0, 1.0,
                    0.05 * rng.normal(size=3), 0.01 * rng.normal(size=3), rng.normal(size=(nf - 2, 3)) + [3, 0, 0])


def _retract(x: EkfState, d):
    y = x.copy()
    y.r, y.v, y.R = x.r + d[0:3], x.v + d[3:6], x.R @ so3_exp(d[6:9])
    y.px, y.pz = x.px + d[9], x.pz + d[10]
    y.bias_acc, y.bias_gyro = x.bias_acc + d[11:14], x.bias_gyro + d[14:17]
    y.features = x.features + d[17:].reshape(-1, 3)
    return y


def _local(x: EkfState, y: EkfState):
    return np.concatenate([y.r - x.r, y.v - x.v, so3_log(x.R.T @ y.R), [y.px - x.px, y.pz - x.pz],
                           y.bias_acc - x.bias_acc, y.bias_gyro - x.bias_gyro, (y.features - x.features).ravel()])


PARAMS = previo.ImuParams(1e-3, 1e-2, 1e-4, 1e-3)


def test_propagation_jacobian_matches_central_differences():
    x = _state()
    acc, gyro, dt = np.array([0.3, -0.2, 9.9]), np.array([0.4, -0.3, 0.8]), 0.05

    def f(d):
        e = MartinelliEkf(_retract(x, d), np.eye(x.dim), PARAMS, 0.01)
        e.propagate(acc, gyro, dt)
        return e.x

    x1 = f(np.zeros(x.dim))
    h = 1e-6
    Jn = np.column_stack([(_local(x1, f(h * e)) - _local(x1, f(-h * e))) / (2 * h) for e in np.eye(x.dim)])
    F, Q = MartinelliEkf(x, np.eye(x.dim), PARAMS, 0.01).transition(acc, gyro, dt)
    np.testing.assert_allclose(F, Jn, atol=1e-8)
    assert np.all(np.linalg.eigvalsh(Q) >= 0)


def test_measurement_jacobian_matches_central_differences():
    x = _state(nf=3)
    T_BC = np.eye(4)
    T_BC[:3, :3] = so3_exp(np.array([0.01, -0.02, 0.005]))
    T_BC[:3, 3] = [0.01, 0.0, -0.02]
    ekf = MartinelliEkf(x, np.eye(x.dim), PARAMS, 0.01, T_BC)
    pC = ((x.landmarks() - x.r) @ x.R - T_BC[:3, 3]) @ T_BC[:3, :3]
    z = pC / np.linalg.norm(pC, axis=1, keepdims=True) + 0.01 * np.array([[1, -1, 0.5], [0, 1, 1], [-1, 0, 1]])
    _y0, H = ekf.measurement(z)
    # y(x [+] d) = B^T z with B at h(x [+] d); to first order only h moves: y(d) - y(0) = -H d, where the
    # numerical side holds B fixed at the nominal prediction
    from previo.filter.martinelli_ekf import _tangent_basis

    Bs = [_tangent_basis(p / np.linalg.norm(p)) for p in pC]

    def pred(d):
        s = _retract(x, d)
        p = ((s.landmarks() - s.r) @ s.R - T_BC[:3, 3]) @ T_BC[:3, :3]
        u = p / np.linalg.norm(p, axis=1, keepdims=True)
        return np.concatenate([B.T @ ui for B, ui in zip(Bs, u, strict=False)])

    h = 1e-6
    Jn = np.column_stack([(pred(h * e) - pred(-h * e)) / (2 * h) for e in np.eye(x.dim)])
    np.testing.assert_allclose(H, Jn, atol=1e-8)
    with pytest.raises(ValueError, match="shape"):
        ekf.measurement(z[:2])


def test_noise_free_data_from_the_true_state_stays_at_the_truth():
    run = martinelli_vi_run(3, 3.0, imu_noise=False, camera_noise=False)
    x0 = EkfState(run.p[0], run.v[0], run.R[0], 2.0, 1.0, run.bias_acc[0], run.bias_gyro[0], np.zeros((0, 3)))
    est = run_ekf(run.imu, run.frame_t_ns, run.bearings, x0, np.eye(17) * 1e-6, run.params, run.bearing_sigma,
                  T_BC=run.T_BC)
    n = len(est.t_ns)
    assert np.abs(est.r - run.p[:n]).max() < 1e-8
    assert attitude_error_deg(est.R, run.R[:n]).max() < 1e-6
    assert np.abs(est.nis).max() < 1e-10


def test_nis_is_consistent_on_the_section_vi_noise():
    # 4-dof measurement per frame (2 features): mean NIS over 100 updates x 2 runs should be near 4
    # (measured 3.7); the identity calibration of the filter adds a small bias, hence the band [3, 5.5].
    nis = []
    for seed in (0, 1):
        run = martinelli_vi_run(seed, 10.0)
        x0 = EkfState(run.p[0], run.v[0], run.R[0], 2.0, 1.0, np.zeros(3), np.zeros(3), np.zeros((0, 3)))
        P0 = np.diag(np.r_[[0.1**2] * 3, [0.05**2] * 3, [np.radians(1)**2] * 3, [0.1**2] * 2, [0.05**2] * 3,
                           [np.radians(0.5)**2] * 3])
        nis.append(run_ekf(run.imu, run.frame_t_ns, run.bearings, x0, P0, run.params, run.bearing_sigma).nis)
    assert 3.0 < np.mean(np.concatenate(nis)) < 5.5


def test_global_frame_state_from_true_closed_form_quantities():
    run = martinelli_vi_run(2, 0.2, imu_noise=False, camera_noise=False)
    R1 = run.R[0]
    G, V, F = R1.T @ [0, 0, -9.81], R1.T @ run.v[0], (run.features - run.p[0]) @ R1
    x = global_frame_state(G, V, F)
    assert attitude_error_deg(x.R, R1) < 1e-9
    np.testing.assert_allclose(x.r, run.p[0], atol=1e-12)
    np.testing.assert_allclose(x.v, run.v[0], atol=1e-12)
    assert abs(x.px - 2.0) < 1e-12 and abs(x.pz - 1.0) < 1e-12
    with pytest.raises(ValueError, match="N_f >= 2"):
        global_frame_state(G, V, F[:1])
    with pytest.raises(ValueError, match="one vertical"):
        global_frame_state(G, V, np.vstack([F[0], F[0] - 0.7 * G / 9.81]))
