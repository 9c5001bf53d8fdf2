"""Closed form (Martinelli eqs. 13-17): exact recovery on noise-free data, the two-solution case, the
camera-IMU transform, the accelerometer-bias columns, the gyro-bias refinement, and bad input."""

import dataclasses

import numpy as np
import pytest
from previo.datasets.imu import ImuData
from previo.geometry.rotations import quat_to_rot
from previo.init import (
    closed_form,
    solve_window,
    window_from_measurements,
    window_from_trajectory,
)
from previo.init.table1 import LANDMARKS, frame_times, motion
from previo.sim import discretize, scenario, simulate, synthesize_imu


def _truth(traj, t, landmarks):
    s = traj.evaluate(np.asarray(t))
    R1 = s.R[0]
    return R1.T @ np.array([0, 0, -9.81]), R1.T @ s.v[0], (landmarks - s.p[0]) @ R1


def _sim(bias_acc0=(0, 0, 0), bias_gyro0=(0, 0, 0), seed=0, duration=0.6):
    s = scenario("martinelli-vi", seed, duration)
    s = dataclasses.replace(s, bias_acc0=np.asarray(bias_acc0, float), bias_gyro0=np.asarray(bias_gyro0, float))
    return s, simulate(s, imu_noise=False, camera_noise=False)


def _window_inputs(d, n):
    tr = d.tracks
    ids = tr[0].ids
    order = np.argsort(d.landmarks.track_id)
    world = d.landmarks.p_W[order][np.searchsorted(d.landmarks.track_id[order], ids)]
    return tr.frame_t_ns[:n], np.stack([tr[j].bearings for j in range(n)]), world


def test_noise_free_simulated_imu_gives_the_truth_to_1e9():
    _s, d = _sim()
    ft, b, world = _window_inputs(d, 6)
    res = closed_form(d.imu, ft, b, d.calibration)  # the true T_BC of the scenario (not the identity)
    assert res.resolvability.count == "unique"
    best = res.solutions[0]
    R1 = quat_to_rot(d.ground_truth.q[0])
    assert abs(np.linalg.norm(best.G) - 9.81) < 1e-12
    assert np.abs(best.G - R1.T @ [0, 0, -9.81]).max() < 1e-9
    assert np.abs(best.V - R1.T @ d.ground_truth.v[0]).max() < 1e-9
    assert np.abs(best.features - (world - d.ground_truth.p[0]) @ R1).max() < 1e-9
    assert best.positive_depths and best.cost < 1e-20


def test_identity_calibration_on_the_miscalibrated_camera_is_biased_but_close():
    _, d = _sim()
    ft, b, _ = _window_inputs(d, 6)
    exact = closed_form(d.imu, ft, b, d.calibration).solutions[0]
    nominal = closed_form(d.imu, ft, b, None).solutions[0]
    assert nominal.cost > 1e3 * max(exact.cost, 1e-30)  # the 0.4-0.6 deg error is visible in the residual
    angle = np.degrees(np.arccos(np.clip(nominal.G @ exact.G / 9.81**2, -1, 1)))
    assert angle < 3.0


def test_three_frames_two_features_return_both_exact_solutions():
    traj = motion("varying")
    t = frame_times(3)
    G, V, _F = _truth(traj, t, LANDMARKS[:2])
    res = solve_window(window_from_trajectory(traj, t, LANDMARKS[:2]))
    assert res.resolvability.count == "two"
    exact = [s for s in res.solutions if s.cost < 1e-18]
    assert len(exact) == 2
    assert min(np.abs(s.G - G).max() + np.abs(s.V - V).max() for s in exact) < 1e-8
    assert np.abs(exact[0].G - exact[1].G).max() > 1e-3  # two distinct gravity directions


def test_constant_acceleration_second_solution_is_the_scaled_scene():
    # The second solution of the constant-acceleration case: X(s) = s X with G(s) = G + (s - 1) A.
    traj = motion("constant-acceleration")
    t = frame_times(5)
    G, V, _F = _truth(traj, t, LANDMARKS[:2])
    A = traj.evaluate(t[:1]).R[0].T @ traj.evaluate(t[:1]).a[0]
    res = solve_window(window_from_trajectory(traj, t, LANDMARKS[:2]))
    exact = [s for s in res.solutions if s.cost < 1e-18]
    assert len(exact) == 2
    other = max(exact, key=lambda s: np.abs(s.V - V).max())
    scale = (other.V @ V) / (V @ V)
    assert np.abs(other.V - scale * V).max() < 1e-8
    assert np.abs(other.G - (G + (scale - 1) * A)).max() < 1e-7
    assert abs(scale - 1) > 1e-3


def _rotating_imu(bias_acc, bias_gyro, duration=2.0):
    """Noise-free IMU at 200 Hz on the 'varying' motion with strong rotation, and 11 frames at 5 Hz."""
    traj = motion("varying", duration=duration + 0.1)
    t = np.arange(0, duration + 0.05, 0.005)
    pw = discretize(traj, t)
    t_ns = (t * 1e9).round().astype(np.int64)
    sim = synthesize_imu(pw, t_ns, None, bias_acc0=bias_acc, bias_gyro0=bias_gyro, noise=False)
    frame_t = np.arange(0, duration + 1e-9, 0.2)
    frame_ns = (frame_t * 1e9).round().astype(np.int64)
    s = pw.evaluate(frame_t)
    pc = np.einsum("nji,nfj->nfi", s.R, LANDMARKS[None] - s.p[:, None])
    G = s.R[0].T @ [0, 0, -9.81]
    return sim.imu, frame_ns, pc / np.linalg.norm(pc, axis=2, keepdims=True), G, s.R[0].T @ s.v[0]


def test_accelerometer_bias_columns_recover_a_constant_bias():
    ba = np.array([0.08, -0.05, 0.1])
    imu, ft, b, G, V = _rotating_imu(ba, np.zeros(3))
    plain = closed_form(imu, ft, b).solutions[0]
    res = closed_form(imu, ft, b, estimate_acc_bias=True)
    best = res.solutions[0]
    assert np.abs(best.bias_acc - ba).max() < 1e-6
    assert np.abs(best.G - G).max() < 1e-6 and np.abs(best.V - V).max() < 1e-6
    assert np.abs(plain.G - G).max() > 1e-3  # without the columns the bias corrupts G


def test_gyro_bias_refinement_recovers_the_bias():
    bg = np.array([0.01, -0.02, 0.015])
    imu, ft, b, G, V = _rotating_imu(np.zeros(3), bg)
    plain = closed_form(imu, ft, b).solutions[0]
    best = closed_form(imu, ft, b, refine_gyro_bias=True).solutions[0]
    assert np.abs(best.bias_gyro - bg).max() < 1e-6
    assert np.abs(best.G - G).max() < 1e-5 and np.abs(best.V - V).max() < 1e-5
    assert abs(np.linalg.norm(best.G) - 9.81) < 1e-12
    assert np.abs(plain.G - G).max() > 10 * np.abs(best.G - G).max()


def test_bad_input_names_the_failed_condition():
    _, d = _sim()
    ft, b, _ = _window_inputs(d, 6)
    with pytest.raises(ValueError, match="n_i <= 2"):
        closed_form(d.imu, ft[:2], b[:2])
    with pytest.raises(ValueError, match="N_f = 1"):
        closed_form(d.imu, ft[:3], b[:3, :1])
    bad = b.copy()
    bad[3, 1, 0] = np.nan
    with pytest.raises(ValueError, match="frame 3 feature 1: non-finite bearing"):
        closed_form(d.imu, ft, bad)
    with pytest.raises(ValueError, match=r"bearings must have shape \(n_i, N_f, 3\)"):
        closed_form(d.imu, ft, b[:4])
    late = ImuData(d.imu.t_ns[5:], d.imu.gyro[5:], d.imu.acc[5:])
    with pytest.raises(ValueError, match="not covered by the IMU samples"):
        closed_form(late, ft, b)
    with pytest.raises(ValueError, match="4x4 T_BC"):
        closed_form(d.imu, ft, b, np.eye(3))
    with pytest.raises(ValueError, match="frame times not increasing at frame 2"):
        closed_form(d.imu, ft[[0, 1, 1, 3, 4, 5]], b)


def test_first_order_gyro_bias_gauss_newton_in_cpp():
    # solve_window's refinement uses the preintegration's first-order bias model, no re-preintegration:
    # it removes most of the bias (to the first-order model error, here < 5e-4 rad/s of 0.02).
    bg = np.array([0.01, -0.02, 0.015])
    imu, ft, b, G, _V = _rotating_imu(np.zeros(3), bg)
    w = window_from_measurements(imu, ft, b)
    plain = solve_window(w).solutions[0]
    best = solve_window(w, refine_gyro_bias=True).solutions[0]
    assert np.abs(best.bias_gyro - bg).max() < 5e-4
    assert np.abs(best.G - G).max() < 0.1 * np.abs(plain.G - G).max()
    assert abs(np.linalg.norm(best.G) - 9.81) < 1e-12
