"""initialize_in_motion: the statuses unique / ambiguous / insufficient / standstill and the state."""

import dataclasses

import numpy as np
import pytest
from previo import NavState
from previo.datasets.imu import ImuData
from previo.geometry.rotations import quat_to_rot
from previo.datasets.tracks import Tracks
from previo.geometry import so3_exp
from previo.init import (
    InitStatus,
    InMotionInit,
    initialize_in_motion,
    refine_window,
)
from previo.sim import scenario, simulate


def _data(duration=1.0):
    s = scenario("martinelli-vi", 4, duration)
    s = dataclasses.replace(s, bias_acc0=np.zeros(3), bias_gyro0=np.zeros(3))
    return simulate(s, imu_noise=False, camera_noise=False)


def test_unique_start_in_motion_gives_the_true_gravity_and_velocity():
    d = _data()
    r = initialize_in_motion(d.imu, d.tracks, d.calibration, min_frames=5)
    assert r.status is InitStatus.UNIQUE, r.reason
    assert r.frames_used == 5
    R1 = quat_to_rot(d.ground_truth.q[0])
    assert np.abs(r.gravity - R1.T @ [0, 0, -9.81]).max() < 1e-9
    assert np.abs(r.velocity - R1.T @ d.ground_truth.v[0]).max() < 1e-9
    # the state is gravity aligned: R_WB G = (0, 0, -g); its world velocity has the true speed
    assert np.abs(np.asarray(r.state.R) @ r.gravity - [0, 0, -9.81]).max() < 1e-9
    assert abs(np.linalg.norm(r.state.v) - np.linalg.norm(d.ground_truth.v[0])) < 1e-9


def test_three_frames_are_ambiguous_and_more_frames_resolve_it():
    d = _data()
    r = initialize_in_motion(d.imu, d.tracks, d.calibration, min_frames=3, max_frames=3)
    assert r.status is InitStatus.AMBIGUOUS, r.reason
    assert len(r.solutions) >= 2
    r = initialize_in_motion(d.imu, d.tracks, d.calibration, min_frames=3, max_frames=8)
    assert r.status is InitStatus.UNIQUE and r.frames_used == 4  # grows the window until the solution is unique


def test_refined_window_of_exact_data_stays_at_the_truth():
    """Noise-free IMU and bearings with zero biases (EuRoC-like flight without outliers, 10 frames from 2 s):
    the closed form is exact (1e-12 m/s); started 1 deg, 0.1 m/s and 0.005 rad/s off it, the MAP over the
    window (IMU-propagated states, landmark vision, gauge prior) brings every frame's tilt, body-frame
    velocity and biases back to the truth (measured 0.014 deg, 0.0023 m/s, 6e-4 m/s^2, 1e-4 rad/s: the prior
    is centred on the start; Levenberg-Marquardt alone stopped at 0.62 deg, 0.11 m/s)."""
    s = scenario("euroc-like", 0, 3.0)
    s = dataclasses.replace(s, bias_acc0=np.zeros(3), bias_gyro0=np.zeros(3),
                            vision=dataclasses.replace(s.vision, outlier_fraction=0.0))
    d = simulate(s, imu_noise=False, camera_noise=False)
    r = initialize_in_motion(d.imu, d.tracks, d.calibration, t_start_ns=int(d.imu.t_ns[0] + 2e9), min_frames=10,
                             max_frames=10, imu_params=d.calibration.imu)
    R0 = np.asarray(r.state.R) @ so3_exp(np.array([np.radians(1.0), 0.0, 0.0]))
    off = dataclasses.replace(r, state=NavState(R0, np.zeros(3), np.asarray(r.state.v) + 0.1),
                              bias_gyro=np.full(3, 0.005))
    ref = refine_window(d.imu, d.tracks, d.calibration, off, d.calibration.imu)
    f0 = int(np.searchsorted(d.tracks.frame_t_ns, r.t_ns))
    assert np.array_equal(ref.t_ns, d.tracks.frame_t_ns[f0:f0 + 10])
    for t, x in zip(ref.t_ns, ref.states, strict=False):
        k = int(np.searchsorted(d.ground_truth.t_ns, t))
        R = quat_to_rot(d.ground_truth.q[k])
        assert np.degrees(np.arccos(min(1.0, (x.R.T @ [0, 0, 1.0]) @ (R.T @ [0, 0, 1.0])))) < 0.05
        assert np.linalg.norm(x.R.T @ x.v - R.T @ d.ground_truth.v[k]) < 0.01
        assert np.abs(x.bias_acc).max() < 0.005 and np.abs(x.bias_gyro).max() < 5e-4
    assert np.all(np.linalg.eigvalsh(ref.covariance_first) > 0) and ref.covariance_last.shape == (15, 15)


def test_refine_window_needs_a_unique_start():
    with pytest.raises(ValueError, match="needs a unique in-motion initialization, got 'ambiguous'"):
        refine_window(None, None, None, InMotionInit(InitStatus.AMBIGUOUS, "two solutions"), None)
    assert InMotionInit("unique", "a value string").status is InitStatus.UNIQUE
    with pytest.raises(ValueError, match="'solved' is not a valid InitStatus"):
        InMotionInit("solved", "a status that does not exist")


def test_insufficient_windows_say_why():
    d = _data()
    r = initialize_in_motion(d.imu, d.tracks, d.calibration, min_frames=2, max_frames=2)
    assert r.status is InitStatus.INSUFFICIENT and "n_i <= 2" in r.reason
    tr = d.tracks
    disjoint = Tracks(tr.frame_t_ns, tr.frame, tr.track_id + 1000 * tr.frame, tr.xn, bearing=tr.bearing)
    r = initialize_in_motion(d.imu, disjoint, d.calibration)
    assert r.status is InitStatus.INSUFFICIENT and "no feature tracked" in r.reason
    r = initialize_in_motion(d.imu, d.tracks, d.calibration, t_start_ns=int(d.imu.t_ns[-1]) + 1)
    assert r.status is InitStatus.INSUFFICIENT


def test_still_imu_reports_standstill():
    d = _data()
    n = len(d.imu)
    still = ImuData(d.imu.t_ns, np.zeros((n, 3)), np.tile([0.0, 0.0, 9.81], (n, 1)))
    r = initialize_in_motion(still, d.tracks, d.calibration)
    assert r.status is InitStatus.STANDSTILL
    # A vibrating standstill (0.3 m/s^2 rms at 60 Hz, as a standing MAV): the same window-mean test as the
    # standstill initializer's says still, where per-sample spreads would not.
    t = (d.imu.t_ns - d.imu.t_ns[0]) * 1e-9
    shake = 0.3 * np.sqrt(2) * np.sin(2 * np.pi * 60 * t)[:, None] * [1.0, 0.5, 0.7]
    r = initialize_in_motion(ImuData(d.imu.t_ns, still.gyro, still.acc + shake), d.tracks, d.calibration)
    assert r.status is InitStatus.STANDSTILL, r.reason
