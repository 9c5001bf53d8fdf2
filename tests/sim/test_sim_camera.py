"""Camera models (against OpenCV, Jacobians against central differences) and the simulated tracks:
geometry of every observation, visibility, noise, outliers, tracker behaviour, bearings-only mode."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
from previo.datasets.camera import EUROC_CAM0, CameraModel
from previo.sim import scenario, simulate, truth_trajectory
from previo.sim.trajectory import PiecewiseTrajectory
from previo.sim.vision import VisionConfig, simulate_tracks

FISHEYE = CameraModel((190.97, 190.97, 254.93, 256.89), "equidistant",
                      (0.00348, 0.000715, -0.00205, 0.000203), (512, 512))  # TUM-VI cam0


def _grid(cam, n=25):
    w, h = cam.resolution
    u, v = np.meshgrid(np.linspace(0, w - 1, n), np.linspace(0, h - 1, n))
    return np.column_stack([u.ravel(), v.ravel()])


@pytest.mark.parametrize("cam", [EUROC_CAM0, FISHEYE], ids=["radtan", "equidistant"])
def test_projection_matches_opencv_and_round_trips(cam):
    rng = np.random.default_rng(0)
    P = np.column_stack([rng.uniform(-0.8, 0.8, (200, 2)), np.ones(200)]) * rng.uniform(0.5, 5, (200, 1))
    uv, front = cam.project(P)
    assert front.all()
    K, D = cam.K, np.array(cam.distortion)
    if cam.distortion_model == "equidistant":
        ref = cv2.fisheye.projectPoints(P[:, None, :], np.zeros(3), np.zeros(3), K, D)[0][:, 0]
    else:
        ref = cv2.projectPoints(P, np.zeros(3), np.zeros(3), K, np.r_[D, 0.0])[0][:, 0]
    np.testing.assert_allclose(uv, ref, atol=1e-6)  # OpenCV computes in double too
    # pixel -> normalized -> pixel over the whole image, to 1e-9 px (a fisheye's corners see rays beyond
    # 90 deg, which have no normalized coordinates: NaN)
    px = _grid(cam)
    xn = cam.pixel_to_normalized(px)
    ok = np.all(np.isfinite(xn), axis=1)
    if cam.distortion_model == "equidistant":
        assert 0.05 < np.mean(~ok) < 0.3
        assert np.all(np.linalg.norm((px[~ok] - cam.intrinsics[2:]) / cam.intrinsics[:2], axis=1) > 1.5)  # theta_d near 90 deg
    else:
        assert ok.all()
    px, xn = px[ok], xn[ok]
    np.testing.assert_allclose(cam.normalized_to_pixel(xn), px, atol=1e-9)
    if cam.distortion_model == "equidistant":
        ref_n = cv2.fisheye.undistortPoints(px[:, None, :], K, D)[:, 0]
    else:
        ref_n = cv2.undistortPoints(px[:, None, :], K, np.r_[D, 0.0],
                                    criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-14))[:, 0]
    near = np.linalg.norm(xn, axis=1) < 3  # OpenCV's fisheye solver stops early far out
    np.testing.assert_allclose(xn[near], ref_n[near], atol=1e-6)


@pytest.mark.parametrize("cam", [EUROC_CAM0, FISHEYE, CameraModel((400, 400, 320, 240))],
                         ids=["radtan", "equidistant", "none"])
def test_distortion_jacobian_matches_central_differences(cam):
    rng = np.random.default_rng(1)
    x = np.vstack([rng.uniform(-0.9, 0.9, (50, 2)), [[0.0, 0.0], [1e-12, 0.0]]])
    J = cam.distort_jacobian(x)
    h = 1e-6
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        num = (cam.distort(x + e) - cam.distort(x - e)) / (2 * h)
        np.testing.assert_allclose(J[:, :, k], num, atol=1e-8)


def test_bad_camera_models_are_rejected():
    with pytest.raises(ValueError, match="needs 4 coefficients"):
        CameraModel((1, 1, 0, 0), "radial-tangential", (0.1,))
    with pytest.raises(ValueError, match="not supported"):
        CameraModel((1, 1, 0, 0), "fov", (0.1,))
    with pytest.raises(ValueError, match="intrinsics"):
        CameraModel((1, 1, 0))


@pytest.fixture(scope="module")
def euroc_like():
    s = scenario("euroc-like", seed=0, duration=20.0)
    return s, simulate(s, imu_noise=False, camera_noise=False), simulate(s, imu_noise=False)


def _camera_points(s, data):
    tr = data.tracks
    st = truth_trajectory(s).evaluate((tr.frame_t_ns - s.t0_ns) * 1e-9)
    T = s.vision.T_BC
    R_WC, p_WC = st.R @ T[:3, :3], st.p + st.R @ T[:3, 3]
    P_W = data.landmarks.position(tr.track_id)
    f = tr.frame
    return np.einsum("nji,nj->ni", R_WC[f], P_W - p_WC[f])


def test_noise_free_observations_are_exact_projections(euroc_like):
    s, clean, _ = euroc_like
    tr = clean.tracks
    P_C = _camera_points(s, clean)
    np.testing.assert_allclose(tr.xn, P_C[:, :2] / P_C[:, 2:3], atol=1e-10)
    np.testing.assert_allclose(tr.bearing, P_C / np.linalg.norm(P_C, axis=1, keepdims=True), atol=1e-10)
    uv, _ = s.vision.camera.project(P_C)
    np.testing.assert_allclose(tr.uv, uv, atol=1e-8)
    # visibility: in front within the depth range, inside the image
    assert np.all(P_C[:, 2] > s.vision.depth_range[0]) and np.all(np.linalg.norm(P_C, axis=1) < s.vision.depth_range[1])
    assert np.all(s.vision.camera.in_image(tr.uv))
    assert not tr.outlier.any()


def test_fisheye_camera_simulation_is_exact():
    s = scenario("pure-rotation", seed=2, duration=3.0)
    s = dataclasses.replace(s, vision=dataclasses.replace(s.vision, camera=FISHEYE, max_features=400))
    d = simulate(s, camera_noise=False)
    P_C = _camera_points(s, d)
    uv, _ = FISHEYE.project(P_C)
    np.testing.assert_allclose(d.tracks.uv, uv, atol=1e-8)
    np.testing.assert_allclose(d.tracks.xn, P_C[:, :2] / P_C[:, 2:3], atol=1e-9)
    # a fisheye sees much wider than EuRoC's cam0: rays beyond 60 deg off the axis are observed
    ang = np.arccos(d.tracks.bearing[:, 2])
    assert ang.max() > np.deg2rad(60) and d.tracks.observations_per_frame().min() > 150


def test_tracker_behaviour(euroc_like):
    s, clean, _ = euroc_like
    tr = clean.tracks
    per = tr.observations_per_frame()
    assert per.max() <= s.vision.max_features and per.min() >= 50  # walls always fill the view
    # every track is one contiguous run of frames (tracks end and never resume), with births all along
    order = np.lexsort((tr.frame, tr.track_id))
    ids, fr = tr.track_id[order], tr.frame[order]
    same = ids[1:] == ids[:-1]
    assert np.all(fr[1:][same] - fr[:-1][same] == 1)
    first = fr[np.r_[True, ~same]]
    assert np.sum(first > 0) > 0.9 * len(first)
    lens = tr.track_lengths()
    # random loss with mean 40 frames combined with leaving the view: a realistic 5-40 frame median
    assert 5 <= np.median(lens) <= 40 and lens.max() > 60
    # re-detection: some points carry several tracks
    assert len(np.unique(clean.landmarks.point_id)) < len(clean.landmarks.track_id)


def test_pixel_noise_and_outliers(euroc_like):
    s, _clean, noisy = euroc_like
    tr = noisy.tracks
    P_C = _camera_points(s, noisy)
    uv_true, _ = s.vision.camera.project(P_C)
    r = tr.uv - uv_true
    inl = ~tr.outlier
    # sigma 1 px from ~50k residuals per axis: 2% tolerance
    np.testing.assert_allclose(r[inl].std(axis=0), s.vision.pixel_sigma, rtol=0.02)
    assert np.abs(r[inl]).max() < 6 * s.vision.pixel_sigma
    frac = tr.outlier.mean()
    assert abs(frac - s.vision.outlier_fraction) < 0.003
    assert np.median(np.linalg.norm(r[tr.outlier], axis=1)) > 50  # gross
    # normalized coordinates are the undistorted noisy pixels
    np.testing.assert_allclose(s.vision.camera.normalized_to_pixel(tr.xn), tr.uv, atol=1e-8)
    # same seed, same tracks
    again = simulate(s, imu_noise=False).tracks
    np.testing.assert_array_equal(again.uv, tr.uv)


def test_bearings_only_mode_noise_and_backwards_points():
    n = 2000
    z = np.zeros((n + 1, 3))
    traj = PiecewiseTrajectory(np.arange(n + 1) * 0.01, np.broadcast_to(np.eye(3), (n + 1, 3, 3)), z, z, z[:-1], z[:-1])
    points = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -2.0], [3.0, 1.0, 0.5]])
    cfg = VisionConfig(CameraModel((1, 1, 0, 0)), np.eye(4), max_features=3, mean_track_length=np.inf,
                       bearing_sigma=np.deg2rad(1.0))
    t_ns = np.arange(n, dtype=np.int64) * 10_000_000
    tr, lm = simulate_tracks(traj, t_ns, 0, points, cfg, np.random.default_rng(3))
    assert tr.num_observations == 3 * n and tr.num_tracks == 3  # all points, all frames, behind included
    b_true = points[lm.point_id] / np.linalg.norm(points[lm.point_id], axis=1, keepdims=True)
    b_true = b_true[np.searchsorted(lm.track_id, tr.track_id)]
    ang = np.arccos(np.clip(np.sum(tr.bearing * b_true, axis=1), -1, 1))
    # angle of a 2-D tangent Gaussian with sigma per axis: Rayleigh, rms = sqrt(2) sigma; 2% tolerance
    np.testing.assert_allclose(np.sqrt(np.mean(ang**2)), np.sqrt(2) * np.deg2rad(1.0), rtol=0.03)
    assert np.all(np.isnan(tr.uv))
    back = tr.bearing[:, 2] <= 0
    assert back.any() and np.all(np.isnan(tr.xn[back])) and np.all(np.isfinite(tr.xn[~back]))


def test_outliers_are_off_without_camera_noise():
    s = scenario("pure-rotation", seed=1, duration=3.0)
    s = dataclasses.replace(s, vision=dataclasses.replace(s.vision, outlier_fraction=0.5))
    assert not simulate(s, camera_noise=False).tracks.outlier.any()
    assert 0.4 < simulate(s).tracks.outlier.mean() < 0.6
