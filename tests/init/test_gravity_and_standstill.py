"""The one gravity alignment (zero yaw as docs/conventions.md defines it), the yaw alignment of a
re-initialization, and the one standstill test on vibrating, still and moving IMU streams."""

import numpy as np
import pytest
from previo.datasets.imu import ImuData
from previo.geometry import so3_exp
from previo.init import detect_standstill, gravity_aligned_rotation, is_standstill, standstill_init, yaw_alignment

G_CASES = ([0, 0, -9.81], [0, 0, 9.81], [3.0, -4.0, -8.0], [9.81, 0, 0], [-9.0, 0.5, 3.0], [0.0, 9.81, 0.0])


@pytest.mark.parametrize("G", G_CASES)
def test_gravity_aligned_rotation_takes_gravity_down_with_zero_yaw(G):
    G = np.asarray(G, float)
    R = gravity_aligned_rotation(G)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(R @ G, [0, 0, -np.linalg.norm(G)], atol=1e-12)
    up_B = -G / np.linalg.norm(G)
    heading_axis = 0 if abs(up_B[0]) < 0.9 else 2  # body x, or body z when body x is near the vertical
    seen_from_above = R[:, heading_axis]
    assert abs(seen_from_above[1]) < 1e-12 and seen_from_above[0] > 0


def test_gravity_aligned_rotation_keeps_the_tilt_and_zeroes_the_yaw():
    """A true attitude yaw(psi) * tilt is recovered up to its yaw: R_est = Rz(-psi) R_true."""
    tilt = so3_exp(np.array([0.2, -0.1, 0.0]))
    for psi in (-2.5, -0.4, 0.0, 1.0, 3.0):
        R_true = so3_exp(np.array([0.0, 0.0, psi])) @ tilt
        R = gravity_aligned_rotation(R_true.T @ [0, 0, -9.81])
        A = yaw_alignment(R_true, R)
        np.testing.assert_allclose(A @ R, R_true, atol=1e-12)
        yaw_est = np.arctan2(R[1, 0], R[0, 0])
        assert abs(yaw_est) < 1e-12


def test_gravity_aligned_rotation_rejects_a_zero_vector():
    with pytest.raises(ValueError, match="finite nonzero 3-vector"):
        gravity_aligned_rotation([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="finite nonzero 3-vector"):
        gravity_aligned_rotation([1.0, 2.0])


def test_yaw_alignment_is_a_rotation_about_z():
    rng = np.random.default_rng(3)
    for _ in range(20):
        R, R_ref = so3_exp(rng.normal(size=3)), so3_exp(rng.normal(size=3))
        A = yaw_alignment(R_ref, R)
        np.testing.assert_allclose(A @ A.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(A[2], [0, 0, 1], atol=1e-15)
        # no other yaw brings A R closer to R_ref (Frobenius)
        best = np.linalg.norm(A @ R - R_ref)
        for d in (-1e-3, 1e-3):
            assert np.linalg.norm(so3_exp(np.array([0.0, 0.0, d])) @ A @ R - R_ref) > best


def _imu(seconds=2.0, rate=200.0, vibration=0.3, moving_after=None, seed=0):
    """A tilted IMU at rest with rotor vibration (zero-mean acceleration of `vibration` m/s^2 std at
    60 Hz plus white noise) and, from `moving_after` s on, a 0.5 m/s^2 push along body x."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * rate)) / rate
    R = so3_exp(np.array([0.1, -0.05, 0.7]))
    f = np.tile(R.T @ [0, 0, 9.81], (t.size, 1))
    f += vibration * np.sqrt(2) * np.sin(2 * np.pi * 60 * t)[:, None] * [1.0, 0.6, 0.8] + rng.normal(0, 0.02, (t.size, 3))
    gyro = 0.003 + rng.normal(0, 0.003, (t.size, 3))
    if moving_after is not None:
        f[t >= moving_after] += [0.5, 0.0, 0.0]
    return ImuData((t * 1e9).astype(np.int64), gyro, f), R


def test_one_standstill_test_for_the_start_and_for_a_window():
    imu, R = _imu()
    assert imu.acc.std(axis=0).max() > 0.2  # vibrating like the EuRoC MAV: per-sample spreads exceed 0.15
    t0, t1 = int(imu.t_ns[0]), int(imu.t_ns[-1])
    assert detect_standstill(imu.t_ns, imu.acc, imu.gyro) >= t1 - int(0.5e9)
    assert is_standstill(imu, t0, t1) and is_standstill(imu, t0, t0 + int(0.3e9))  # a short window too
    r = standstill_init(imu.t_ns, imu.acc, imu.gyro)
    up = np.asarray(r.state.R).T @ [0, 0, 1.0]
    assert np.degrees(np.arccos(up @ (R.T @ [0, 0, 1.0]))) < 0.2  # tilt of the truth
    assert abs(np.arctan2(r.state.R[1, 0], r.state.R[0, 0])) < 1e-12  # zero yaw (the truth's is 0.7 rad)

    moving, _ = _imu(moving_after=1.2)
    assert not is_standstill(moving, t0, t1) and not is_standstill(moving, int(1.0e9), int(1.6e9))
    assert is_standstill(moving, t0, int(1.1e9))
    assert detect_standstill(moving.t_ns, moving.acc, moving.gyro) < int(1.2e9)
    falling = ImuData(imu.t_ns, imu.gyro, imu.acc * 0.5)  # steady but not 1 g: not at rest
    assert not is_standstill(falling, t0, t1)
