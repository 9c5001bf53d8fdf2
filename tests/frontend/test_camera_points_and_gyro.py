"""The front-end's OpenCV adapter against the camera model it adapts (an independent numpy
implementation), the one table of model names, the gyro rotation hint against closed forms, and keyframe
selection."""

from __future__ import annotations

import numpy as np
import pytest
from frontend_scene import equidistant_calibration
from previo.datasets.calibration import Calibration
from previo.datasets.camera import DISTORTION_ALIASES, DISTORTION_MODELS, CameraModel
from previo.frontend import CameraPoints, FrontendConfig, body_rotation, camera_rotation
from previo.frontend.keyframes import KeyframeSelector
from previo.geometry import so3_exp


@pytest.mark.parametrize("calibration", [Calibration.euroc_default(), equidistant_calibration()],
                         ids=["radtan", "equidistant"])
def test_undistortion_matches_the_camera_model(calibration):
    model = calibration.camera
    cam = CameraPoints.from_calibration(calibration)
    w, h = model.resolution
    px = np.random.default_rng(0).uniform((0, 0), (w - 1, h - 1), (2000, 2))
    px = np.r_[px, [[0, 0], [w - 1, h - 1], [0, h - 1], [w - 1, 0]]]  # the corners: strongest distortion
    xn = cam.pixel_to_normalized(px)
    np.testing.assert_allclose(xn, model.pixel_to_normalized(px), atol=1e-10)
    np.testing.assert_allclose(cam.normalized_to_pixel(xn), px, atol=1e-8)
    np.testing.assert_allclose(cam.normalized_to_pixel(xn), model.normalized_to_pixel(xn), atol=1e-8)
    P = np.c_[xn, np.ones(len(xn))] * np.random.default_rng(1).uniform(0.5, 20.0, (len(xn), 1))
    uv, front = model.project(P)
    assert front.all()
    np.testing.assert_allclose(cam.project(P), uv, atol=1e-8)
    np.testing.assert_array_equal(cam.in_image(px, 3.0), model.in_image(px, 3.0))
    assert cam.model is model and cam.K is not model.K and np.array_equal(cam.K, model.K)


def test_radtan_undistortion_reprojects_to_its_tolerance():
    """Radial-tangential undistortion stops at a reprojection error of 1e-12 px (camera_points.py): over a
    grid of the EuRoC cam0 image with its corners every point reprojects within 2e-12 px (the 1e-12 of the
    criterion plus OpenCV's projection rounding, ~1e-13 px at these coordinates)."""
    cam = CameraPoints.from_calibration(Calibration.euroc_default())
    w, h = cam.resolution
    u, v = np.meshgrid(np.linspace(0, w - 1, 48), np.linspace(0, h - 1, 31))
    px = np.c_[u.ravel(), v.ravel()]
    err = np.abs(cam.normalized_to_pixel(cam.pixel_to_normalized(px)) - px).max()
    assert err < 2e-12, err


@pytest.mark.parametrize("calibration", [Calibration.euroc_default(), equidistant_calibration()],
                         ids=["radtan", "equidistant"])
def test_pixel_jacobian_matches_central_differences(calibration):
    """d px / d xn from OpenCV's projection Jacobian against central differences of distort (h = 1e-6,
    truncation ~1e-10 of entries ~450 px), over the image and at its corners."""
    cam = CameraPoints.from_calibration(calibration)
    w, h = cam.resolution
    px = np.r_[np.random.default_rng(2).uniform((0, 0), (w - 1, h - 1), (200, 2)), [[0, 0], [w - 1, h - 1]]]
    xn = cam.pixel_to_normalized(px)
    step = 1e-6
    J_num = np.stack([(cam.normalized_to_pixel(xn + step * e) - cam.normalized_to_pixel(xn - step * e)) / (2 * step)
                      for e in np.eye(2)], axis=2)
    np.testing.assert_allclose(cam.pixel_jacobian(xn), J_num, rtol=0, atol=1e-5)


def test_camera_points_from_sensor_yaml_fields():
    """A dict of sensor.yaml fields becomes the one CameraModel (aliases mapped by its table), and its
    checks are the model's."""
    cam = CameraPoints.from_calibration({"intrinsics": [458.654, 457.296, 367.215, 248.375],
                                         "distortion_model": "radtan",
                                         "distortion_coefficients": [-0.28, 0.07, 0.0002, 0.00002],
                                         "resolution": [752, 480]})
    assert isinstance(cam.model, CameraModel)
    assert cam.model.distortion_model == "radial-tangential" and cam.resolution == (752, 480)
    assert CameraModel((1, 1, 0, 0), "Fisheye", (0, 0, 0, 0)).distortion_model == "equidistant"
    assert set(DISTORTION_ALIASES.values()) <= set(DISTORTION_MODELS)
    with pytest.raises(ValueError, match="must be \\[fx, fy, cx, cy\\]"):
        CameraPoints(CameraModel((1, 1, 0), "none", (), (10, 10)))
    with pytest.raises(ValueError, match="needs 4 coefficients, got 2"):
        CameraPoints.from_calibration({"intrinsics": [1, 1, 0, 0], "distortion_model": "radtan",
                                       "distortion": [0.1, 0.2], "resolution": [10, 10]})
    with pytest.raises(ValueError, match="'fov' is not supported"):
        CameraModel((1, 1, 0, 0), "fov", (0.1,))
    with pytest.raises(ValueError, match="no field 'resolution'"):
        CameraPoints.from_calibration({"intrinsics": [1, 1, 0, 0], "distortion_model": "none", "distortion": []})
    with pytest.raises(ValueError, match="needs the camera's resolution"):
        CameraPoints(CameraModel((1, 1, 0, 0)))
    with pytest.raises(TypeError, match="adapts a CameraModel, got dict"):
        CameraPoints({"intrinsics": [1, 1, 0, 0]})


def test_body_rotation_integrates_the_gyro_with_zero_order_hold():
    t = np.arange(0, 201) * 5_000_000  # 200 Hz for 1 s
    w = np.tile([0.3, -0.2, 0.5], (len(t), 1))
    bg = np.array([0.01, 0.02, -0.03])
    # Constant rate: Exp((w - bg) (t1 - t0)), also for bounds between samples.
    R = body_rotation(t, w + bg, 12_345_678, 987_654_321, bias_gyro=bg)
    np.testing.assert_allclose(R, so3_exp(w[0] * (987_654_321 - 12_345_678) * 1e-9), atol=1e-12)
    # Piecewise rates: the product of the held samples' rotations.
    w2 = np.random.default_rng(1).normal(0, 1, (len(t), 3))
    R2 = body_rotation(t, w2, t[3], t[7])
    expected = np.eye(3)
    for k in range(3, 7):
        expected = expected @ so3_exp(w2[k] * 0.005)
    np.testing.assert_allclose(R2, expected, atol=1e-12)
    # Zero-length intervals (on a sample or between samples) and an end past the last sample (held).
    np.testing.assert_array_equal(body_rotation(t, w2, t[5], t[5]), np.eye(3))
    np.testing.assert_array_equal(body_rotation(t, w2, t[5] + 7, t[5] + 7), np.eye(3))
    np.testing.assert_allclose(body_rotation(t, w2, t[-1] - 1_000_000, t[-1] + 2_000_000),
                               so3_exp(w2[-2] * 0.001) @ so3_exp(w2[-1] * 0.002), atol=1e-12)
    with pytest.raises(ValueError, match="no gyro sample at or before"):
        body_rotation(t, w, -1, 10)
    with pytest.raises(ValueError, match="rows"):
        body_rotation(t[:-1], w, 0, 10)


def test_camera_rotation_conjugates_by_the_extrinsics():
    R_BC = Calibration.euroc_default().R_BC
    R_B = so3_exp(np.array([0.1, -0.3, 0.2]))
    R_C = camera_rotation(R_BC, R_B)
    # A camera-frame vector rotated by R_C equals the body rotation applied in body coordinates.
    v_c = np.array([0.3, -0.4, 1.0])
    np.testing.assert_allclose(R_BC @ (R_C @ v_c), R_B @ (R_BC @ v_c), atol=1e-12)


def test_keyframe_reasons():
    cfg = FrontendConfig(kf_min_parallax_px=10.0, kf_min_tracked_ratio=0.5, kf_max_interval_s=0.5)
    f = 400.0
    sel = KeyframeSelector(cfg, f)
    ids = np.arange(100)
    xn = np.random.default_rng(0).uniform(-0.5, 0.5, (100, 2))
    assert sel.decide(0, ids, xn, False) == (True, "first", 0.0)
    # 5 px of parallax: not yet; 11 px: parallax.
    sel.add_rotation(np.eye(3))
    kf, _, par = sel.decide(50_000_000, ids, xn + 5 / f, False)
    assert not kf and abs(par - 5 * np.sqrt(2)) < 1e-9
    sel.add_rotation(np.eye(3))
    assert sel.decide(100_000_000, ids, xn + 8 / f, False)[:2] == (True, "parallax")
    # A pure rotation moves every point but makes no parallax once compensated.
    R = so3_exp(np.array([0.0, 0.05, 0.0]))
    b = np.c_[xn + 8 / f, np.ones(100)] @ R  # R^T b: the same directions in the rotated camera
    rotated = b[:, :2] / b[:, 2:]
    sel.add_rotation(R)
    kf, _, par = sel.decide(150_000_000, ids, rotated, False)
    assert not kf and par < 1e-6
    # Losing more than half of the keyframe's tracks.
    sel.add_rotation(R)
    assert sel.decide(200_000_000, ids[:40], rotated[:40], False)[:2] == (True, "track_loss")
    # Time.
    sel.add_rotation(np.eye(3))
    assert sel.decide(710_000_000, ids[:40], rotated[:40], False)[:2] == (True, "time")
    assert sel.decide(720_000_000, ids[:40], rotated[:40], True)[:2] == (True, "reset")
