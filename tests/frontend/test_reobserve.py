"""Re-observation of old landmarks (docs/frontend.md, Re-observation): the map search through its compiled
kernel (previo._core.search_map_points; the kernel's own tests are cpp/tests/vision), the map points that
must be skipped (behind the camera, outside the image, on its border, without texture), and a rendered
look-away-and-back sequence whose re-found points keep their ids and land on their 3D points."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from frontend_scene import R_BASE
from previo._core import search_map_points
from previo.datasets.calibration import Calibration
from previo.datasets.camera import CameraModel
from previo.frontend import CameraPoints, Frontend, FrontendConfig, camera_rotation
from previo.frontend.camera_points import median
from previo.frontend.map_points import LandmarkMap, triangulate
from previo.frontend.patch_align import PyramidAtlas, patch_texture, reference_tiles
from previo.frontend.reproject import WARP_STEP_PX, Reprojector, neighbour_pixels
from previo.sim.render import Renderer, render_frames
from previo.sim.trajectory import Signal, SmoothTrajectory

W, H, F = 320, 240, 250.0
CAM = CameraPoints(CameraModel((F, F, 160.0, 120.0), resolution=(W, H)))


def textured(seed: int = 0, size=(H, W)) -> np.ndarray:
    """Random blobs blurred by 1.5 px: corners and gradients everywhere."""
    rng = np.random.default_rng(seed)
    img = cv2.resize(rng.uniform(0, 255, (size[0] // 6, size[1] // 6)).astype(np.float32), size[::-1],
                     interpolation=cv2.INTER_NEAREST)
    return np.clip(cv2.GaussianBlur(img, (0, 0), 1.5), 0, 255).astype(np.uint8)


def _search(cur: np.ndarray, tiles: np.ndarray, A: np.ndarray, px: np.ndarray, predicted: np.ndarray, levels: int = 1):
    """search_map_points in cur for points whose reference pixels px map with the affine warps A (K, 2, 2)."""
    nb = np.stack((px, px + WARP_STEP_PX * A[:, :, 0], px + WARP_STEP_PX * A[:, :, 1]), axis=1)
    atlas = PyramidAtlas(cur, levels)
    cfg = FrontendConfig()
    return search_map_points(atlas.levels(), tiles, nb, np.ascontiguousarray(predicted, float), (W, H), levels, WARP_STEP_PX, cfg.reobserve_min_texture, cfg.reobserve_min_ncc,
                             cfg.reobserve_max_shift_px)


def test_search_recovers_a_subpixel_shift_under_a_brightness_change():
    ref = textured(1)
    shift = np.array([1.3, -0.7])
    M = np.float32([[1, 0, shift[0]], [0, 1, shift[1]]])
    cur = cv2.warpAffine(ref.astype(np.float32), M, (W, H), flags=cv2.INTER_LINEAR) * 0.8 + 20  # no clipping
    px = np.array([[110.0, 80.0], [200.5, 150.2], [60.0, 170.0]])
    assert (patch_texture(ref, px) > FrontendConfig().reobserve_min_texture).all()
    tiles = reference_tiles(PyramidAtlas(ref, 1).levels(), px)
    found, u = _search(np.rint(cur).astype(np.uint8), tiles, np.repeat(np.eye(2)[None], len(px), 0), px, px)
    assert found.all()
    # 0.01-0.02 px at the integer pixels, 0.12 px at (200.5, 150.2): the template sampled half-way between
    # pixels is smoothed by the bilinear interpolation more than the image it is compared with.
    np.testing.assert_allclose(u[[0, 2]] - px[[0, 2]], np.tile(shift, (2, 1)), atol=0.03)
    np.testing.assert_allclose(u[1] - px[1], shift, atol=0.15)


def test_search_with_an_affine_warp_of_the_reference_patch():
    """The current image is the reference scaled by 1.6 about p: with the neighbours' pixels of A = 1.6 I
    the warped template matches and the alignment (at the search level of det A = 2.56, level 0) lands on p."""
    ref = textured(2)
    p = np.array([150.0, 110.0])
    s = 1.6
    M = np.float32([[s, 0, (1 - s) * p[0]], [0, s, (1 - s) * p[1]]])
    cur = np.rint(cv2.warpAffine(ref.astype(np.float32), M, (W, H), flags=cv2.INTER_LINEAR)).astype(np.uint8)
    tiles = reference_tiles(PyramidAtlas(ref, 1).levels(), p[None])
    found, u = _search(cur, tiles, s * np.eye(2)[None], p[None], p[None] + (1.5, -1.0))
    assert found[0]
    np.testing.assert_allclose(u[0], p, atol=0.1)


def test_patch_neighbours_of_a_pure_rotation_give_the_rotation_homography():
    """For a rotation about the optical centre every depth gives the same warp: the derivative of
    K R^T K^-1 (here a rotation about the optical axis by 0.2 rad: the 2D rotation itself)."""
    a = 0.2
    R_cur = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    nb = neighbour_pixels(CAM, np.array([[0.0, 0.0, 3.0]]), np.eye(3)[None], np.zeros((1, 3)), np.array([[160.0, 120.0]]),
                          R_cur, np.zeros(3))
    A = np.stack((nb[0, 1] - nb[0, 0], nb[0, 2] - nb[0, 0]), axis=1) / WARP_STEP_PX
    np.testing.assert_allclose(A, R_cur[:2, :2].T, atol=1e-9)


class _Scene:
    """A reference keyframe at the origin looking at a textured image, and map points to search for."""

    def __init__(self):
        self.img = textured(3)
        self.map = LandmarkMap()
        self.kf = self.map.add_keyframe(0, np.eye(3), np.zeros(3))
        self.atlas = PyramidAtlas(self.img, 2)
        self.cfg = FrontendConfig(reobserve=True)

    def add(self, lid: int, px, depth: float = 3.0, X=None, tiles=None) -> None:
        px = np.asarray(px, float).reshape(1, 2)
        if X is None:
            X = np.c_[CAM.pixel_to_normalized(px), [1.0]] * depth
        t = reference_tiles(self.atlas.levels(), px) if tiles is None else tiles
        self.map.add([lid], X, self.kf, px, t, 0, 1)

    def find(self, image=None):
        atlas = PyramidAtlas(self.img if image is None else image, self.cfg.reobserve_levels)
        return Reprojector(CAM, self.cfg).find(self.map, lambda: atlas, np.eye(3), np.zeros(3), np.zeros(0, np.int64),
                                               np.zeros((0, 2)), 50)


def test_a_good_point_is_found_at_its_pixel_with_its_id():
    sc = _Scene()
    sc.add(7, (120.0, 90.0))
    rf = sc.find()
    assert rf.ids.tolist() == [7]
    np.testing.assert_allclose(rf.pixels[0], (120.0, 90.0), atol=0.05)


def test_a_point_behind_the_camera_is_skipped():
    sc = _Scene()
    sc.add(1, (120.0, 90.0), X=np.array([[0.1, 0.1, -3.0]]))  # behind the current (and reference) camera
    sc.add(2, (120.0, 90.0), X=np.array([[0.0, 0.0, 0.05]]))  # 5 cm in front: below the 0.1 m minimum
    rf = sc.find()
    assert len(rf.ids) == 0 and rf.searched == 0


def test_a_point_outside_the_image_is_skipped():
    sc = _Scene()
    sc.add(1, (120.0, 90.0), X=np.array([[50.0, 0.0, 1.0]]))  # 50 focal lengths to the side
    sc.add(2, (120.0, 90.0), X=np.array([[1.0, 0.0, 1.0]]))  # just outside: u = 160 + 250
    sc.add(3, (120.0, 90.0), X=np.array([[np.nan, 0.0, 1.0]]))  # a point the back-end could not estimate
    rf = sc.find()
    assert len(rf.ids) == 0 and rf.searched == 0


@pytest.mark.parametrize("px", [(0.0, 120.0), (3.0, 50.0), (160.0, 239.0), (318.5, 200.0)])
def test_a_point_on_the_image_border_is_skipped(px):
    sc = _Scene()
    sc.add(1, px)
    rf = sc.find()
    assert len(rf.ids) == 0 and rf.searched == 0


def test_a_point_with_a_textureless_patch_is_skipped():
    sc = _Scene()
    flat = np.full((1, 3, 32, 32), 128.0, np.float32)
    sc.add(1, (120.0, 90.0), tiles=flat)  # a reference patch without texture
    blank = sc.img.copy()
    blank[40:140, 170:300] = 90  # a flat region where the second point projects
    sc.add(2, (230.0, 90.0))
    sc.img = blank
    rf = sc.find()
    assert len(rf.ids) == 0 and rf.searched == 2
    assert patch_texture(blank, np.array([[230.0, 90.0]]))[0] < FrontendConfig().reobserve_min_texture


def test_points_whose_patch_warp_cannot_be_computed_are_skipped(monkeypatch):
    """A neighbour behind the camera has a NaN pixel (neighbour_pixels): such candidates are searched for
    nothing and counted, also when every candidate of the frame has one."""
    from previo.frontend import reproject

    sc = _Scene()
    sc.add(1, (120.0, 90.0))
    sc.add(2, (200.0, 150.0))
    monkeypatch.setattr(reproject, "neighbour_pixels", lambda *a, **k: np.full((2, 3, 2), np.nan))
    rf = sc.find()
    assert len(rf.ids) == 0 and rf.searched == 2 and (sc.map.n_failed == 1).all()


def test_search_of_no_points_and_of_diverged_predictions_does_not_raise():
    img = textured(4)
    px = np.array([[100.0, 100.0]] * 3)
    tiles = reference_tiles(PyramidAtlas(img, 1).levels(), px)
    found, u = _search(img, tiles[:0], np.zeros((0, 2, 2)), px[:0], px[:0])
    assert found.shape == (0,) and u.shape == (0, 2)
    found, _ = _search(img, tiles, np.repeat(np.eye(2)[None], 3, 0), px, np.array([[np.nan, 50.0], [100.0, 100.0],
                                                                                 [1e12, -1e12]]))
    assert found.tolist() == [False, True, False]


def test_search_names_the_argument_of_a_wrong_shape():
    img = textured(4)
    atlas = PyramidAtlas(img, 1)
    tiles = reference_tiles(atlas.levels(), np.array([[100.0, 100.0]]))
    good = {"levels": atlas.levels(), "tiles": tiles, "neighbour_px": np.zeros((1, 3, 2)),
            "predicted_px": np.zeros((1, 2)), "image_size": (W, H), "top_level": 1, "warp_step_px": 4.0, "min_texture": 4.0, "min_ncc": 0.9, "max_shift_px": 6.0}
    for name, bad, says in (("neighbour_px", np.zeros((2, 3, 2)), "neighbour_px"), ("predicted_px", np.zeros((1, 3)),
                            "predicted_px"), ("top_level", 2, "top_level"), ("levels", atlas.levels()[:1] * 2, "level 1")):
        with pytest.raises(ValueError, match=says):
            search_map_points(**{**good, name: bad})


def test_triangulation_rejects_parallel_rays_and_points_behind():
    X = np.array([[0.3, -0.2, 4.0], [0.0, 0.0, -4.0]])
    p1 = np.array([0.5, 0.0, 0.0])
    xn0 = X[:, :2] / X[:, 2:]
    xn1 = (X - p1)[:, :2] / (X - p1)[:, 2:]
    Xt, ok = triangulate(np.repeat(np.eye(3)[None], 2, 0), np.zeros((2, 3)), xn0, np.eye(3), p1, xn1, np.deg2rad(3), 1e-3)
    assert ok.tolist() == [True, False]
    np.testing.assert_allclose(Xt[0], X[0], atol=1e-9)
    _, ok = triangulate(np.eye(3)[None], np.zeros((1, 3)), xn0[:1], np.eye(3), np.array([0.01, 0, 0]), xn0[:1],
                        np.deg2rad(3), 1e-3)
    assert not ok[0]  # 1 cm baseline at 4 m: below 3 degrees


def test_frontend_skips_bad_map_points_pushed_by_a_back_end():
    """Map points the back-end could send badly (behind, far outside, NaN) are skipped frame after frame."""
    img = textured(4)
    fe = Frontend(CAM, FrontendConfig(reobserve=True))
    fe.map.add_keyframe(0, np.eye(3), np.zeros(3))
    tiles = reference_tiles(PyramidAtlas(img, 2).levels(), np.array([[100.0, 100.0]] * 3))
    fe.map.add([1000, 1001, 1002], [[0, 0, -2.0], [80.0, 0, 1.0], [np.nan, 0, 1.0]], 0, [[100.0, 100.0]] * 3, tiles,
               0, 1)
    assert fe.update_landmarks([1000, 5], [[0, 0, -3.0], [0, 0, 1.0]]) == 1
    for k in range(3):
        out = fe.process(k * 50_000_000, np.roll(img, k, axis=1), pose=np.eye(4))
        assert not np.isin([1000, 1001, 1002], out.ids).any()
        assert out.stats.reobserve_searched == 0
    with pytest.raises(ValueError, match="pose"):
        fe.process(10**9, img, pose=np.ones((4, 4)))


def _look_away_and_back():
    """3 s: the camera slides 0.5 m sideways while it looks at a wall, turns 1.4 rad away and back."""
    w = 2 * np.pi / 3.0
    pos = Signal([0.0, 0.0, 1.5], amp=[[0.25, 0.25, 0.0]], freq=[[2 * w, 2 * w, 1.0]], phase=[[0.0, 0.0, 0.0]])
    ang = Signal([0.7, 0.0, 0.0], amp=[[0.7, 0.0, 0.0]], freq=[[w, 1.0, 1.0]], phase=[[-np.pi / 2, 0.0, 0.0]])
    return SmoothTrajectory(pos, ang, 3.0, R_BASE)


@pytest.fixture(scope="module")
def away_and_back():
    """The look-away-and-back sequence rendered for a small (376 x 240) radial-tangential camera: the
    calibration, renderer, frames, true body attitudes and positions, gyro hints and camera poses."""
    cam = CameraModel((230.0, 230.0, 188.0, 120.0), "radial-tangential", (-0.28, 0.07, 0.0, 0.0), (376, 240))
    cal = Calibration(cam, Calibration.euroc_default().T_BC, 20.0)
    renderer = Renderer(cal, seed=4)
    traj = _look_away_and_back()
    times = np.arange(60) * 0.05
    frames = list(render_frames(renderer, traj, times, seed=4))
    s = traj.evaluate(times)
    T_BC = np.asarray(cal.T_BC, float)
    hints = [None] + [camera_rotation(T_BC[:3, :3], a.T @ b) for a, b in zip(s.R[:-1], s.R[1:], strict=False)]
    T_WB = np.tile(np.eye(4), (len(times), 1, 1))
    T_WB[:, :3, :3], T_WB[:, :3, 3] = s.R, s.p
    return cal, renderer, frames, s.R, s.p, hints, T_WB @ T_BC


def test_rendered_look_away_and_back_refinds_old_landmarks_on_their_points(away_and_back):
    cal, renderer, frames, R_WB, p_WB, hints, T_WC = away_and_back
    fe = Frontend(cal, FrontendConfig(reobserve=True, max_features=80))
    anchors: dict[int, np.ndarray] = {}
    last: dict[int, int] = {}
    refound_err = []
    for k, ((t, img), h) in enumerate(zip(frames, hints, strict=False)):
        out = fe.process(t, img, h, pose=T_WC[k])
        new = [i for i, lid in enumerate(out.ids) if int(lid) not in anchors]
        if new:
            anchors.update(zip(out.ids[new].tolist(), renderer.surface_points(R_WB[k], p_WB[k], out.pixels[new]), strict=False))
        back = [i for i, lid in enumerate(out.ids) if int(lid) in last and last[int(lid)] < k - 5]
        if back:
            uv, vis = renderer.project(R_WB[k], p_WB[k], np.array([anchors[int(out.ids[i])] for i in back]))
            refound_err.extend(np.where(vis, np.linalg.norm(uv - out.pixels[back], axis=1), np.inf))
        last.update({int(lid): k for lid in out.ids})
    e = np.array(refound_err)
    print(f"re-found after >= 5 frames away: {len(e)}, median {np.median(e):.3f} px, max {e.max():.2f} px, "
          f"map {len(fe.map)} points")
    assert len(e) >= 20  # the first wall comes back into view: many of its landmarks keep their ids
    assert np.median(e) < 1.0 and np.mean(e > 3.0) <= 0.05


def test_sparse_image_alignment_predicts_tracks_better_than_the_gyro(away_and_back):
    """The sequence translates at up to 0.5 m/s: the gyro prediction (points at infinity) leaves the
    parallax to KLT, the image alignment's motion includes it."""
    cal, _, frames, _, _, hints, T_WC = away_and_back
    err = {}
    for prior in ("gyro", "image"):
        fe = Frontend(cal, FrontendConfig(reobserve=True, max_features=80, motion_prior=prior))
        outs = [fe.process(t, img, h, pose=T) for (t, img), h, T in zip(frames, hints, T_WC, strict=False)]
        err[prior] = np.array([o.stats.prediction_px for o in outs[1:]])
    ran = np.flatnonzero(np.abs(err["image"] - err["gyro"]) > 1e-9)  # frames where the alignment ran
    print(f"alignment ran in {len(ran)} frames; guess error median gyro {np.median(err['gyro'][ran]):.2f} px, "
          f"image {np.median(err['image'][ran]):.2f} px")
    assert len(ran) >= 20
    assert np.median(err["image"][ran]) < 0.6 * np.median(err["gyro"][ran])


def test_map_keeps_the_most_refound_then_the_newest_points_when_capped():
    m = LandmarkMap()
    k = m.add_keyframe(0, np.eye(3), np.zeros(3))
    m.add(np.arange(6), np.ones((6, 3)), k, np.zeros((6, 2)), np.zeros((6, 3, 32, 32)), 0, 1)
    m.n_found[[1, 2]] = (3, 1)
    m.cap(4)
    assert sorted(m.ids.tolist()) == [1, 2, 4, 5] and m.rows([1, 5, 0]).tolist()[2] == -1
    m.remove([2])
    assert m.ids.tolist() == [1, 4, 5] and len(m.keyframes) == 1
    m.remove([1, 4, 5])
    assert len(m) == 0 and len(m.keyframes) == 0  # a keyframe no point refers to is dropped


def test_map_tiles_follow_their_points_through_removal_reuse_and_growth():
    """Tiles live in slots that removed points free and new points reuse; the store grows when full."""
    m = LandmarkMap()
    k = m.add_keyframe(0, np.eye(3), np.zeros(3))
    tile = lambda i: np.full((1, 2, 32, 32), float(i), np.float32)
    for i in range(100):  # one at a time: the store grows past its first 64 slots
        m.add([i], np.ones((1, 3)), k, np.zeros((1, 2)), tile(i), 0, 1)
    m.remove(list(range(0, 100, 3)))
    m.add(np.arange(100, 140), np.ones((40, 3)), k, np.zeros((40, 2)), np.concatenate([tile(i) for i in range(100, 140)]),
          0, 1)
    rows = np.arange(len(m))
    assert (m.tiles_of(rows)[:, :, 5, 7] == m.ids[:, None]).all()
    assert len(np.unique(m.slot)) == len(m) and m.slot.max() < 107  # 34 freed slots reused before new ones
    m.cap(50)
    assert len(m) == 50 and (m.tiles_of(np.arange(50))[:, 1, 0, 0] == m.ids).all()


def test_median_is_numpy_median():
    rng = np.random.default_rng(1)
    for n in (1, 2, 3, 20, 141):
        x = rng.normal(size=n) * 10
        assert median(x) == float(np.median(x)) and median(list(x)) == float(np.median(x))


def test_reference_tiles_and_texture_patches_are_the_bilinear_samples():
    """The compiled tiles (and texture patches) sample like patch_align.bilinear, border repeated: the
    same float32 values, also for pixels near and beyond the image border."""
    from previo.frontend.patch_align import TILE, bilinear, to_level

    img = textured(5)
    levels = PyramidAtlas(img, 2).levels()
    px = np.array([[100.3, 80.7], [2.0, 3.5], [318.2, 239.0], [-5.0, 250.0]])
    tiles = reference_tiles(levels, px)
    g = np.arange(TILE) - 0.5 * (TILE - 1)
    for lvl, im in enumerate(levels):
        c = to_level(px, lvl)
        x = np.broadcast_to(c[:, 0, None, None] + g[None, None, :], (len(px), TILE, TILE))
        y = np.broadcast_to(c[:, 1, None, None] + g[None, :, None], (len(px), TILE, TILE))
        ref = bilinear(im[None], np.zeros(len(px), np.int64), x, y)[0].astype(np.float32)
        np.testing.assert_array_equal(tiles[:, lvl], ref)
    flat = np.full((H, W), 77, np.uint8)
    assert (patch_texture(flat, px) == 0).all() and (patch_texture(img, px[:1]) > 4).all()
