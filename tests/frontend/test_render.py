"""The renderer: geometry (ray casting and projection agree, hits lie on the box), image formation
(pure-rotation views are related by the infinite homography, noise level, motion blur, determinism) and
the EuRoC layout it writes."""

from __future__ import annotations

import numpy as np
import pytest
from frontend_scene import R_BASE, equidistant_calibration, looking_around
from previo.datasets.calibration import Calibration, read_camera_yaml
from previo.datasets.camera import CameraModel
from previo.datasets.euroc import read_camera_list
from previo.sim.render import (
    Renderer,
    Room,
    RoomTexture,
    render_frames,
    render_sequence,
)

POSE = (R_BASE, np.array([0.4, -0.7, 1.3]))


@pytest.fixture(scope="module")
def renderer():
    return Renderer(Calibration.euroc_default(), seed=3)


@pytest.mark.parametrize("calibration", [Calibration.euroc_default(), equidistant_calibration()],
                         ids=["radtan", "equidistant"])
def test_surface_points_project_back_to_their_pixels(calibration):
    r = Renderer(calibration, texture=RoomTexture(Room(texel=0.05)))
    rng = np.random.default_rng(0)
    w, h = calibration.camera.resolution
    px = rng.uniform((0, 0), (w - 1, h - 1), (500, 2))
    for yaw in (0.0, 1.0, 2.5):
        c, s = np.cos(yaw), np.sin(yaw)
        R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ R_BASE
        X = r.surface_points(R, POSE[1], px)
        on_face = np.min(np.abs(np.c_[X - np.array(r.room.lo), X - np.array(r.room.hi)]), axis=1)
        assert on_face.max() < 1e-9  # every hit lies on one of the six planes
        assert np.all(X >= np.array(r.room.lo) - 1e-9) and np.all(X <= np.array(r.room.hi) + 1e-9)
        uv, visible = r.project(R, POSE[1], X)
        assert visible.all()
        np.testing.assert_allclose(uv, px, atol=1e-6)


def test_pure_rotation_views_are_related_by_the_infinite_homography():
    """Undistorted pinhole: image_2(x) = image_1(K R_C1C2 K^-1 x) for a rotation about the optical centre;
    rendering both and warping one onto the other agrees to the texture's sampling error."""
    import cv2

    cam = CameraModel((400.0, 400.0, 320.0, 240.0), "none", (), (640, 480))
    cal = Calibration(cam, np.eye(4))
    r = Renderer(cal, seed=4)
    R1 = R_BASE @ np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)  # camera z horizontal
    yaw = 0.15
    c, s = np.cos(yaw), np.sin(yaw)
    R2 = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ R1
    p = np.array([0.3, 0.2, 1.4])
    im1, im2 = r.render_albedo(R1, p), r.render_albedo(R2, p)
    H = cam.K @ (R1.T @ R2) @ np.linalg.inv(cam.K)  # x_1 ~ H x_2
    warped = cv2.warpPerspective(im1, H, (640, 480), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                 borderValue=-1)
    valid = warped >= 0
    valid = cv2.erode(valid.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    assert valid.mean() > 0.7
    diff = np.abs(warped - im2)[valid]
    assert np.median(diff) < 1.0 and np.percentile(diff, 99) < 12.0
    # A wrong rotation (1 degree more) is clearly worse: the check can fail.
    c, s = np.cos(yaw + 0.017), np.sin(yaw + 0.017)
    H_bad = cam.K @ (R1.T @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ R1) @ np.linalg.inv(cam.K)
    bad = cv2.warpPerspective(im1, H_bad, (640, 480), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP)
    assert np.median(np.abs(bad - im2)[valid]) > 5 * max(np.median(diff), 0.2)


def test_noise_gain_and_determinism(renderer):
    rng = np.random.default_rng(7)
    clean = renderer.render_albedo(*POSE)
    noisy = renderer.render(*POSE, rng, gain_sigma=0.0, noise_sigma=2.0).astype(float)
    mid = (clean > 10) & (clean < 245)  # away from clipping
    resid = (noisy - clean)[mid]
    assert abs(np.std(resid) - np.sqrt(4 + 1 / 12)) < 0.05 and abs(np.mean(resid)) < 0.05  # N(0, 2) + rounding
    a = renderer.render(*POSE, np.random.default_rng(1), gain_sigma=0.05, noise_sigma=2.0)
    b = renderer.render(*POSE, np.random.default_rng(1), gain_sigma=0.05, noise_sigma=2.0)
    c = renderer.render(*POSE, np.random.default_rng(2), gain_sigma=0.05, noise_sigma=2.0)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_motion_blur_smooths_the_image(renderer):
    traj = looking_around(1.0, yaw_amp=0.8, yaw_freq=4.5)  # ~3 rad/s at t = 0.5 s
    t = np.array([0.5])

    def sharpness(exposure):
        (_, img), = render_frames(renderer, traj, t, exposure_s=exposure, blur_samples=7, noise_sigma=0.0,
                                  gain_sigma=0.0)
        gx = np.diff(img.astype(float), axis=1)
        return np.mean(gx * gx)

    assert sharpness(0.01) < 0.7 * sharpness(0.0)


@pytest.mark.slow
def test_render_sequence_writes_the_euroc_layout(tmp_path):
    cal = Calibration.euroc_default()
    traj = looking_around(0.5)
    times = np.arange(5) * 0.05
    stamps = render_sequence(traj, times, cal, tmp_path / "mav0", seed=5, t0_ns=1_000_000_000)
    assert stamps == [1_000_000_000 + 50_000_000 * k for k in range(5)]
    t_ns, names, _ = read_camera_list(tmp_path / "mav0" / "cam0" / "data.csv")
    assert list(t_ns) == stamps and names == [f"{t}.png" for t in stamps]
    cam, T_BS, rate = read_camera_yaml(tmp_path / "mav0" / "cam0" / "sensor.yaml")
    assert cam.intrinsics == cal.camera.intrinsics and cam.distortion == cal.camera.distortion
    np.testing.assert_allclose(T_BS, cal.T_BC) and rate == 20.0
    import cv2

    renderer = Renderer(cal, texture=RoomTexture(Room(), seed=5))
    expected = list(render_frames(renderer, traj, times, seed=5, t0_ns=1_000_000_000))
    for (t, img), name in zip(expected, names, strict=False):
        png = cv2.imread(str(tmp_path / "mav0" / "cam0" / "data" / name), cv2.IMREAD_UNCHANGED)
        assert png.dtype == np.uint8 and np.array_equal(png, img)  # lossless, deterministic


def test_textures_cut_from_real_frames(shared_data):
    src = shared_data / "euroc" / "V1_01_easy" / "mav0" / "cam0" / "data"
    room = Room(texel=0.01)
    tex = RoomTexture(room, seed=0, source=str(src))
    img = Renderer(Calibration.euroc_default(), room, tex).render_albedo(*POSE)
    assert img.std() > 20 and 20 < img.mean() < 235


def test_bad_input(renderer, tmp_path):
    with pytest.raises(ValueError, match="outside the room"):
        renderer.render_albedo(R_BASE, np.array([5.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match="lo < hi"):
        Room(lo=(0, 0, 0), hi=(1, -1, 1))
    with pytest.raises(ValueError, match="strictly increasing"):
        next(render_frames(renderer, looking_around(1.0), np.array([0.1, 0.1])))
    with pytest.raises(FileNotFoundError, match="no images"):
        RoomTexture(Room(), source=str(tmp_path))
    cam = CameraModel((400.0, 400.0, 320.0, 240.0))
    with pytest.raises(ValueError, match="resolution"):
        Renderer(Calibration(cam, np.eye(4)))
