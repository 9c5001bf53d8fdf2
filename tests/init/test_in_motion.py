"""initialize_in_motion: the statuses unique / ambiguous / insufficient / standstill and the state."""

import dataclasses

import numpy as np
from previo.datasets.imu import ImuData
from previo.datasets.rotations import quat_to_rot
from previo.datasets.tracks import Tracks
from previo.init import gravity_aligned_rotation, initialize_in_motion
from previo.sim import scenario, simulate


def _data(duration=1.0):
    s = scenario("martinelli-vi", 4, duration)
    s = dataclasses.replace(s, bias_acc0=np.zeros(3), bias_gyro0=np.zeros(3))
    return simulate(s, imu_noise=False, camera_noise=False)


def test_unique_start_in_motion_gives_the_true_gravity_and_velocity():
    d = _data()
    r = initialize_in_motion(d.imu, d.tracks, d.calibration, min_frames=5)
    assert r.status == "unique", r.reason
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
    assert r.status == "ambiguous", r.reason
    assert len(r.solutions) >= 2
    r = initialize_in_motion(d.imu, d.tracks, d.calibration, min_frames=3, max_frames=8)
    assert r.status == "unique" and r.frames_used == 4  # grows the window until the solution is unique


def test_insufficient_windows_say_why():
    d = _data()
    r = initialize_in_motion(d.imu, d.tracks, d.calibration, min_frames=2, max_frames=2)
    assert r.status == "insufficient" and "n_i <= 2" in r.reason
    tr = d.tracks
    disjoint = Tracks(tr.frame_t_ns, tr.frame, tr.track_id + 1000 * tr.frame, tr.xn, bearing=tr.bearing)
    r = initialize_in_motion(d.imu, disjoint, d.calibration)
    assert r.status == "insufficient" and "no feature tracked" in r.reason
    r = initialize_in_motion(d.imu, d.tracks, d.calibration, t_start_ns=int(d.imu.t_ns[-1]) + 1)
    assert r.status == "insufficient"


def test_still_imu_reports_standstill():
    d = _data()
    n = len(d.imu)
    still = ImuData(d.imu.t_ns, np.zeros((n, 3)), np.tile([0.0, 0.0, 9.81], (n, 1)))
    r = initialize_in_motion(still, d.tracks, d.calibration)
    assert r.status == "standstill"


def test_gravity_aligned_rotation():
    for G in ([0, 0, -9.81], [0, 0, 9.81], [3.0, -4.0, -8.0], [9.81, 0, 0]):
        R = gravity_aligned_rotation(G)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(R @ np.asarray(G, float), [0, 0, -np.linalg.norm(G)], atol=1e-12)
