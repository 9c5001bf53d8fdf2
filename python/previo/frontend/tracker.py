"""The feature tracker: pyramidal KLT with a forward-backward check, RANSAC, re-detection, keyframes.

Per frame (Forster et al. section VII run an SVO front-end at camera rate and the smoother on keyframes):
1. predict each track's position in the new image from the camera rotation since the last good frame
   (gyro-aided, when a rotation hint is given; points assumed at infinity), else its last position;
2. track it with pyramidal Lucas-Kanade from that guess, track back, and drop it if the round trip misses
   its start by more than fb_threshold_px;
3. reject outliers by RANSAC on undistorted normalized coordinates: a fundamental matrix (epipolar
   geometry of a general motion) or, when the rotation-compensated median flow is below
   low_parallax_px, a homography (standstill and pure rotation, where F is not defined);
4. top up the tracks with bucketed corners (detect.py) when enough are missing;
5. decide whether the frame is a keyframe (keyframes.py).
With re-observation on (FrontendConfig.reobserve) and a camera pose given per frame, the map points that
no live track covers are searched before step 4 (reproject.py) and continue under their old ids, and at
keyframes the tracks with enough parallax become map points (map_points.py).
Black frames (intensity std below black_std) and frozen frames (identical to the previous image) are
skipped with an empty observation set: the next good frame is tracked from the last good one, as after
dropped frames, unless more than max_gap_s have passed, then every track is ended ("reset").
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from previo.frontend.camera_points import CameraPoints, homogeneous, median, row_norms
from previo.frontend.config import FrontendConfig
from previo.frontend.detect import CornerDetector
from previo.frontend.image_align import sparse_align
from previo.frontend.keyframes import KeyframeSelector
from previo.frontend.map_points import LandmarkMap, triangulate
from previo.frontend.patch_align import (
    PATCH,
    PyramidAtlas,
    patch_texture,
    reference_tiles,
)
from previo.frontend.reproject import Reprojector
from previo.frontend.stereo import StereoMatcher

_I3 = np.eye(3)


@dataclass
class FrameStats:
    """What happened to the tracks in one frame."""

    t_ns: int
    tracked: int = 0  # tracks continued from the previous good frame
    new: int = 0  # tracks started in this frame
    lost_klt: int = 0  # KLT failed or left the image
    rejected_fb: int = 0  # forward-backward check failed
    rejected_ransac: int = 0  # RANSAC outliers
    reset: int = 0  # tracks ended because the frame gap exceeded max_gap_s
    ransac_model: str = ""  # "F", "H" or "" (too few points)
    flags: tuple = ()  # any of "black", "frozen" (frame skipped), "gap" (dropped frames), "reset"
    is_keyframe: bool = False
    keyframe_reason: str = ""  # "first", "parallax", "track_loss", "time", "reset"
    parallax_px: float = 0.0  # median rotation-compensated parallax to the last keyframe
    stereo_matched: int = 0  # features found in the right image (stereo only)
    stereo_rejected: int = 0  # right-image matches failing the forward-backward or epipolar check
    reobserved: int = 0  # map points re-found (tracks continuing an old landmark id)
    reobserve_searched: int = 0  # map points aligned in this frame
    map_points: int = 0  # points in the landmark map
    prediction_px: float = float("nan")  # median distance of the KLT guesses from the tracked positions
    timing_ms: dict = field(default_factory=dict)

    @property
    def total(self) -> int:
        return self.tracked + self.new

    @property
    def rejected(self) -> int:
        return self.rejected_fb + self.rejected_ransac

    @property
    def skipped(self) -> bool:
        return "black" in self.flags or "frozen" in self.flags


@dataclass
class FrameTracks:
    """The front-end's output for one frame: landmark ids with their undistorted normalized coordinates
    (x/z, y/z in the camera frame) and distorted pixels, and the track length so far (observations)."""

    t_ns: int
    ids: np.ndarray  # (N,) int64
    normalized: np.ndarray  # (N, 2) float64
    pixels: np.ndarray  # (N, 2) float64
    track_lengths: np.ndarray  # (N,) int
    stats: FrameStats
    right_pixels: np.ndarray | None = None  # (N, 2) stereo: right-image pixels, NaN where unmatched
    right_normalized: np.ndarray | None = None  # (N, 2) stereo: right normalized coordinates, NaN if unmatched

    @property
    def is_keyframe(self) -> bool:
        return self.stats.is_keyframe

    def __len__(self) -> int:
        return len(self.ids)


def _predict(cam: CameraPoints, xn: np.ndarray, px: np.ndarray, R_prev_cur: np.ndarray) -> np.ndarray:
    """Pixels of bearings xn (prev camera) seen from a camera rotated by R_prev_cur (points at infinity);
    tracks rotated behind the camera or out of the image keep their last pixel."""
    b = homogeneous(xn) @ R_prev_cur  # rows: (R^T b)^T
    front = b[:, 2] > 0.1
    pred = px.astype(np.float64)  # a new array
    if front.any():
        p = cam.project(b[front])
        inside = cam.in_image(p)
        idx = np.flatnonzero(front)[inside]
        pred[idx] = p[inside]
    return pred.astype(np.float32)


def _line_distance_px(lines: np.ndarray, h: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Pixel distance of points h (N, 3) from lines (N, 3) in normalized coordinates, to first order: with
    u - u_h = J (x - x_h), the line n.x + c = 0 is (J^-T n).(u - u_h) = -(l.h) in pixels."""
    n0, n1 = lines[:, 0], lines[:, 1]
    a, b, c, d = J[:, 0, 0], J[:, 0, 1], J[:, 1, 0], J[:, 1, 1]
    g = np.hypot(d * n0 - c * n1, a * n1 - b * n0) / np.abs(a * d - b * c)  # |J^-T n|
    return np.abs(np.sum(lines * h, axis=1)) / g


class Frontend:
    """Monocular feature tracker. `process(t_ns, image, rotation_hint)` returns a FrameTracks.

    calibration: a CameraModel, a Calibration, a CameraPoints, or any object or dict with intrinsics,
    distortion_model, distortion_coefficients, resolution (a Kalibr / EuRoC camera sensor.yaml's fields).
    rotation_hint: R_{C_prev C_cur}, the rotation of this frame's camera relative to the previous frame
    given to process() (from the gyro: see gyro.camera_rotation); it is used to predict feature positions
    and to compensate the parallax of keyframe selection and of the RANSAC model choice.
    right: optional calibration of a second camera (with .camera and .T_BC, as is `calibration` then):
    process(..., image_right=...) also matches every feature into the right image (stereo.py).
    pose: T_WC (4x4), this frame's camera pose in the world (the online estimate or the IMU prediction);
    with config.reobserve it feeds the landmark map (`self.map`; a back-end may push refined points with
    `update_landmarks`) and the search for map points.
    """

    def __init__(self, calibration, config: FrontendConfig | None = None, right=None):
        self.cam = CameraPoints.from_calibration(calibration)
        self.cfg = config or FrontendConfig()
        self.stereo: StereoMatcher | None = None
        if right is not None:
            if not (hasattr(calibration, "T_BC") and hasattr(right, "T_BC")):
                raise ValueError("stereo needs both calibrations with T_BC (camera pose in the body frame)")
            T_C0C1 = np.linalg.inv(np.asarray(calibration.T_BC, float)) @ np.asarray(right.T_BC, float)
            self.stereo = StereoMatcher(self.cam, CameraPoints.from_calibration(right), T_C0C1, self.cfg)
        self.detector = CornerDetector(self.cfg, self.cam.resolution)
        self.keyframes = KeyframeSelector(self.cfg, self.cam.focal)
        cfg = self.cfg
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, cfg.klt_iterations, cfg.klt_epsilon)
        self._klt: dict[str, Any] = {"winSize": (cfg.klt_window, cfg.klt_window), "maxLevel": cfg.klt_levels,
                                     "criteria": criteria, "flags": cv2.OPTFLOW_USE_INITIAL_FLOW}
        # With a gyro prediction only the translation parallax is left to search: the forward pass uses
        # gyro_levels pyramid levels, and the backward pass, which starts at the previous positions where a
        # correct track must return, fb_levels (measured on the 3.5 rad/s burst: same outlier rate).
        # Without one both search the full pyramid (1 % outliers instead of 3 % on the burst).
        self._klt_gyro = dict(self._klt, maxLevel=min(cfg.gyro_levels, cfg.klt_levels))
        self._klt_back = dict(self._klt, maxLevel=min(cfg.fb_levels, cfg.klt_levels))
        self._next_id = 0
        self._ids = np.zeros(0, np.int64)
        self._px = np.zeros((0, 2), np.float32)
        self._xn = np.zeros((0, 2))
        self._len = np.zeros(0, int)
        # Per track: first observation time, and the first observation made with a known pose.
        self._t0 = np.zeros(0, np.int64)
        self._f_ok = np.zeros(0, bool)
        self._f_xn = np.zeros((0, 2))
        self._f_R = np.zeros((0, 3, 3))
        self._f_p = np.zeros((0, 3))
        self.map: LandmarkMap | None = LandmarkMap() if cfg.reobserve else None
        self._reproject = Reprojector(self.cam, cfg) if cfg.reobserve else None
        self._good_img: np.ndarray | None = None  # last good image, tracks are relative to it
        self._good_pose = None  # its camera pose (R_WC, p_WC), when given
        self._good_atlas: PyramidAtlas | None = None  # its pyramid, when built
        self._good_t: int | None = None
        self._R_good_cur: np.ndarray | None = np.eye(3)  # rotation since the last good frame (None when a hint was missing)
        self._last_t: int | None = None
        self._last_raw: np.ndarray | None = None
        self._intervals: list[float] = []
        self._lost_since_detect = 0

    @property
    def num_tracks(self) -> int:
        return len(self._ids)

    def update_landmarks(self, ids, X_W) -> int:
        """Refined world points for landmark ids (e.g. from the back-end); ids not in the map are ignored.
        Returns the number of map points updated (0 without re-observation)."""
        return self.map.update_points(ids, X_W) if self.map is not None else 0

    def _check_image(self, image, resolution=None) -> np.ndarray:
        img = np.asarray(image)
        if img.ndim == 3 and img.shape[2] in (3, 4):
            img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
        if img.ndim != 2:
            raise ValueError(f"image must be a 2-D grayscale array, got shape {img.shape}")
        if img.dtype != np.uint8:
            raise ValueError(f"image must be uint8 (8-bit grayscale), got {img.dtype}")
        w, h = resolution or self.cam.resolution
        if img.shape != (h, w):
            raise ValueError(f"image is {img.shape[1]}x{img.shape[0]} but the calibration says {w}x{h}")
        return np.ascontiguousarray(img)

    @staticmethod
    def _check_hint(rotation_hint):
        if rotation_hint is None:
            return None
        R = np.asarray(rotation_hint, dtype=float)
        if R.shape != (3, 3) or not np.isfinite(R).all() or np.abs(R @ R.T - _I3).max() > 1e-6:
            raise ValueError("rotation_hint must be a finite 3x3 rotation matrix R_{C_prev C_cur}")
        return R

    @staticmethod
    def _check_pose(pose):
        if pose is None:
            return None
        T = np.asarray(pose, dtype=float)
        if T.shape != (4, 4) or not np.isfinite(T).all() or np.abs(T[:3, :3] @ T[:3, :3].T - _I3).max() > 1e-6:
            raise ValueError("pose must be a finite 4x4 rigid transform T_WC (camera pose in the world)")
        return T[:3, :3], T[:3, 3]

    def _accumulate(self, R) -> None:
        if R is None:
            self._R_good_cur = None
            self.keyframes.add_rotation(None)
            return
        if self._R_good_cur is not None:
            self._R_good_cur = self._R_good_cur @ R
        self.keyframes.add_rotation(R)

    def _output(self, stats: FrameStats, keep: bool = True) -> FrameTracks:
        if not keep:
            return FrameTracks(stats.t_ns, np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros((0, 2)),
                               np.zeros(0, int), stats)
        return FrameTracks(stats.t_ns, self._ids.copy(), self._xn.copy(), self._px.astype(np.float64),
                           self._len.copy(), stats)

    _TRACK_ARRAYS = ("_ids", "_px", "_xn", "_len", "_t0", "_f_ok", "_f_xn", "_f_R", "_f_p")

    def _drop(self, keep: np.ndarray) -> None:
        """Keep the tracks selected by keep (mask or indices); the map remembers the length of ended ones."""
        if self.map is not None and len(self.map):
            ended = np.ones(len(self._ids), bool)
            ended[keep] = False
            r = self.map.rows(self._ids[ended])
            self.map.n_obs[r[r >= 0]] = self._len[ended][r >= 0]
        for name in self._TRACK_ARRAYS:
            setattr(self, name, getattr(self, name)[keep])

    def _append(self, ids, px, lengths, t0) -> None:
        n = len(ids)
        new: dict[str, np.ndarray] = {
            "_ids": np.asarray(ids, np.int64), "_px": np.asarray(px, np.float32), "_xn": self.cam.pixel_to_normalized(px),
            "_len": np.asarray(lengths, int), "_t0": np.asarray(t0, np.int64), "_f_ok": np.zeros(n, bool),
            "_f_xn": np.zeros((n, 2)), "_f_R": np.zeros((n, 3, 3)), "_f_p": np.zeros((n, 3))}
        for name in self._TRACK_ARRAYS:
            setattr(self, name, np.concatenate((getattr(self, name), new[name])))

    def process(self, t_ns: int, image, rotation_hint=None, image_right=None, pose=None) -> FrameTracks:
        t_start = time.perf_counter()
        img = self._check_image(image)
        pose = self._check_pose(pose)
        if image_right is not None and self.stereo is None:
            raise ValueError("image_right given but the front-end has no right calibration (Frontend(..., right=...))")
        img_r = None if self.stereo is None or image_right is None else self._check_image(image_right, self.stereo.right.resolution)
        R_hint = self._check_hint(rotation_hint)
        t_ns = int(t_ns)
        if self._last_t is not None and t_ns <= self._last_t:
            raise ValueError(f"frame timestamps must increase: t_ns={t_ns} after {self._last_t}")
        stats = FrameStats(t_ns)
        flags: list[str] = []
        if self._last_t is not None:
            dt = (t_ns - self._last_t) * 1e-9
            if self._intervals and dt > self.cfg.gap_factor * median(self._intervals):
                flags.append("gap")
            self._intervals = (self._intervals + [dt])[-20:]
            self._accumulate(R_hint)
        self._last_t = t_ns

        # Identical to the previous image: a sparse grid of pixels first (almost every moving frame differs
        # there), the whole image only when those agree.
        frozen = (self._last_raw is not None and bool((img[::16, ::16] == self._last_raw[::16, ::16]).all())
                  and cv2.norm(img, self._last_raw, cv2.NORM_INF) == 0)
        self._last_raw = img.copy()
        _, std = cv2.meanStdDev(img)
        black = float(std[0, 0]) < self.cfg.black_std
        if black or frozen:
            stats.flags = tuple(flags + ["black" if black else "frozen"])
            stats.timing_ms["total"] = 1e3 * (time.perf_counter() - t_start)
            return self._output(stats, keep=False)

        reset = False
        if self._good_img is not None and self._good_t is not None and (t_ns - self._good_t) * 1e-9 > self.cfg.max_gap_s:
            stats.reset = len(self._ids)
            self._drop(np.zeros(len(self._ids), bool))
            flags.append("reset")
            reset = True
        atlas = None  # the image pyramid, built when the map or the motion prior needs it

        def atlas_of() -> PyramidAtlas:
            nonlocal atlas
            atlas = atlas or PyramidAtlas(img, self.cfg.reobserve_levels)
            return atlas

        if len(self._ids):
            self._track(img, stats, atlas_of)
        if self.map is not None and pose is not None:
            t_r = time.perf_counter()
            n_room = self.cfg.max_features - len(self._ids)
            if n_room > 0 and len(self.map):
                assert self._reproject is not None
                rf = self._reproject.find(self.map, atlas_of, pose[0], pose[1], self._ids, self._px, n_room)
                if len(rf.ids):
                    self._append(rf.ids, rf.pixels, rf.n_obs + 1, self.map.t_first_ns[self.map.rows(rf.ids)])
                stats.reobserved, stats.reobserve_searched = len(rf.ids), rf.searched
            stats.timing_ms["reobserve"] = 1e3 * (time.perf_counter() - t_r)
        t1 = time.perf_counter()
        # Detect when enough tracks are missing and enough were lost since the last detection (an image
        # region without corners is not searched again every frame).
        n_missing = self.cfg.max_features - len(self._ids)
        self._lost_since_detect += stats.lost_klt + stats.rejected_fb + stats.rejected_ransac + stats.reset
        need = max(self.cfg.redetect_min_missing, 1)
        if len(self._ids) == 0 or (n_missing >= need and self._lost_since_detect >= need):
            self._lost_since_detect = 0
            new = self.detector.detect(img, self._px, n_missing)
            if len(new):
                n = len(new)
                self._append(np.arange(self._next_id, self._next_id + n, dtype=np.int64), new, np.ones(n, int),
                             np.full(n, t_ns, np.int64))
                self._next_id += n
                stats.new = n
        stats.timing_ms["detect"] = 1e3 * (time.perf_counter() - t1)
        self._good_img, self._good_t, self._R_good_cur = self._last_raw, t_ns, np.eye(3)  # a copy: callers may reuse buffers
        self._good_pose, self._good_atlas = pose, atlas

        kf, reason, parallax = self.keyframes.decide(t_ns, self._ids, self._xn, reset)
        stats.is_keyframe, stats.keyframe_reason, stats.parallax_px = kf, reason, parallax
        if self.map is not None and pose is not None:
            t_m = time.perf_counter()
            unposed = ~self._f_ok
            self._f_ok[unposed], self._f_xn[unposed] = True, self._xn[unposed]
            self._f_R[unposed], self._f_p[unposed] = pose[0], pose[1]
            if kf:
                self._add_map_points(t_ns, img, atlas, pose[0], pose[1])
            stats.map_points = len(self.map)
            stats.timing_ms["map"] = 1e3 * (time.perf_counter() - t_m)
        stats.flags = tuple(flags)
        out = self._output(stats)
        if img_r is not None and self.stereo is not None:
            t2 = time.perf_counter()
            sr = self.stereo.match(img, img_r, self._px, self._xn)
            out.right_pixels, out.right_normalized = sr.pixels, sr.normalized
            stats.stereo_matched = int(np.count_nonzero(sr.matched))
            stats.stereo_rejected = sr.rejected_fb + sr.rejected_epipolar
            stats.timing_ms["stereo"] = 1e3 * (time.perf_counter() - t2)
        stats.timing_ms["total"] = 1e3 * (time.perf_counter() - t_start)
        return out

    def _image_prior(self, R_prev_cur: np.ndarray, atlas_of) -> np.ndarray | None:
        """KLT guesses from sparse image alignment (image_align.py) started at the gyro rotation: the live
        tracks of map points (depth known from the previous frame's pose) are projected with the refined
        motion, the others rotated with it (at infinity); None where it cannot run (no previous pose, fewer
        than 8 map points among the tracks)."""
        if self.map is None or self._good_pose is None or self._good_img is None:
            return None
        r = self.map.rows(self._ids)
        have = np.flatnonzero(r >= 0)
        if len(have) < 8:
            return None
        R_WP, p_WP = self._good_pose
        P_prev = (self.map.X[r[have]] - p_WP) @ R_WP
        if self._good_atlas is None:
            self._good_atlas = PyramidAtlas(self._good_img, self.cfg.reobserve_levels)
        R_cp, t_cp, _ = sparse_align(self.cam, self._good_atlas, atlas_of(), self._px[have].astype(float), P_prev,
                                     R_prev_cur.T, np.zeros(3), self.cfg.reobserve_levels)
        guess = _predict(self.cam, self._xn, self._px, R_cp.T)
        Pc = P_prev @ R_cp.T + t_cp
        front = Pc[:, 2] > 0.1
        if front.any():
            uv = self.cam.project(Pc[front])
            inside = self.cam.in_image(uv)
            guess[have[front][inside]] = uv[inside].astype(np.float32)
        return guess

    def _track(self, img: np.ndarray, stats: FrameStats, atlas_of) -> None:
        cfg = self.cfg
        assert self._good_img is not None
        t0 = time.perf_counter()
        prev = self._px
        R = self._R_good_cur
        guess = None
        if R is not None and cfg.motion_prior == "image":
            guess = self._image_prior(R, atlas_of)
        if guess is None:
            guess = _predict(self.cam, self._xn, prev, R) if R is not None else prev.copy()
        stats.timing_ms["prior"] = 1e3 * (time.perf_counter() - t0)
        guess0 = guess.copy()  # KLT writes its result into the guess
        cur, st, _ = cv2.calcOpticalFlowPyrLK(self._good_img, img, prev, guess,
                                              **(self._klt_gyro if R is not None else self._klt))
        cur = cur.reshape(-1, 2)
        ok = st.ravel().astype(bool) & self.cam.in_image(cur, border=1.0)
        stats.lost_klt = int(np.count_nonzero(~ok))
        if ok.any():
            stats.prediction_px = median(row_norms(cur[ok] - guess0[ok]))
        idx = np.flatnonzero(ok)
        if len(idx):
            back, st_b, _ = cv2.calcOpticalFlowPyrLK(img, self._good_img, cur[idx], prev[idx].copy(),
                                                     **(self._klt_back if R is not None else self._klt))
            err = row_norms(back.reshape(-1, 2) - prev[idx])
            fb = st_b.ravel().astype(bool) & (err < cfg.fb_threshold_px)
            stats.rejected_fb = int(np.count_nonzero(~fb))
            idx = idx[fb]
        t1 = time.perf_counter()
        stats.timing_ms["klt"] = 1e3 * (t1 - t0)
        xn_cur = self.cam.pixel_to_normalized(cur[idx])
        if len(idx) >= cfg.min_ransac_points:
            inl, model = self._ransac(self._xn[idx], xn_cur, R)
            stats.ransac_model = model
            stats.rejected_ransac = int(np.count_nonzero(~inl))
            idx, xn_cur = idx[inl], xn_cur[inl]
        stats.timing_ms["ransac"] = 1e3 * (time.perf_counter() - t1)
        self._drop(idx)
        self._len += 1
        self._px, self._xn = cur[idx].astype(np.float32), xn_cur
        stats.tracked = len(idx)

    def _add_map_points(self, t_ns: int, img: np.ndarray, atlas, R_WC: np.ndarray, p_WC: np.ndarray) -> None:
        """Triangulate the tracks not yet in the map from their first posed observation and this keyframe,
        and store those with a textured, whole reference patch (this keyframe's) in the map."""
        lmap = self.map
        assert lmap is not None
        cand = np.flatnonzero(self._f_ok & (self._len >= 2) & (lmap.rows(self._ids) < 0))
        if len(cand) == 0:
            return
        X, ok = triangulate(self._f_R[cand], self._f_p[cand], self._f_xn[cand], R_WC, p_WC, self._xn[cand],
                            np.deg2rad(self.cfg.triangulate_min_deg), 2.0 / self.cam.focal)
        cand, X = cand[ok], X[ok]
        px = self._px[cand].astype(np.float64)
        inside = self.cam.in_image(px, border=0.5 * PATCH + 2)
        cand, X, px = cand[inside], X[inside], px[inside]
        if len(cand):
            textured = patch_texture(img, px) >= self.cfg.reobserve_min_texture
            cand, X, px = cand[textured], X[textured], px[textured]
        if len(cand) == 0:
            return
        k = lmap.add_keyframe(t_ns, R_WC, p_WC)
        tiles = reference_tiles((atlas or PyramidAtlas(img, self.cfg.reobserve_levels)).levels(), px)
        lmap.add(self._ids[cand], X, k, px, tiles, self._t0[cand], self._len[cand])
        lmap.prune(self.cfg.reobserve_max_failed)
        lmap.cap(self.cfg.reobserve_max_points)

    def _ransac(self, x0: np.ndarray, x1: np.ndarray, R_prev_cur) -> tuple[np.ndarray, str]:
        """Inlier mask and model ("F" or "H") of RANSAC on normalized coordinates."""
        cfg = self.cfg
        thr = cfg.ransac_threshold_px / self.cam.focal
        if R_prev_cur is not None:
            b = homogeneous(x0) @ R_prev_cur
            front = b[:, 2] > 1e-6
            comp = np.where(front[:, None], b[:, :2] / np.where(front, b[:, 2], 1.0)[:, None], x0)
        else:
            comp = x0
        flow_px = self.cam.focal * median(row_norms(x1 - comp))
        if flow_px < cfg.low_parallax_px:
            M, mask = cv2.findHomography(x0, x1, cv2.RANSAC, thr, maxIters=500, confidence=cfg.ransac_confidence)
            model = "H"
        else:
            M, mask = cv2.findFundamentalMat(x0, x1, cv2.FM_RANSAC, thr, cfg.ransac_confidence)
            model = "F"
        if mask is None or M is None:  # degenerate sample set: keep the KLT/FB survivors
            return np.ones(len(x0), bool), ""
        return self._pixel_inliers(M[:3], model, x0, x1), model

    def _pixel_inliers(self, M: np.ndarray, model: str, x0: np.ndarray, x1: np.ndarray) -> np.ndarray:
        """Inliers of the fitted model by OpenCV's RANSAC errors (H: transfer error in the current image; F:
        the larger distance to the epipolar lines in the two images), measured in pixels through the
        local pixel Jacobian J = d px / d xn. The fit's threshold is in normalized units, 1 px / focal,
        which near the border of a distorted image is a fraction of a pixel (0.5 px in the EuRoC cam0
        corners, where J shrinks by up to 1.95 x), and rejects good tracks there."""
        h0, h1 = homogeneous(x0), homogeneous(x1)
        if model == "H":
            J1 = self.cam.pixel_jacobian(x1)
            p = h0 @ M.T
            r = p[:, :2] / p[:, 2:] - x1
            err = row_norms(np.einsum("nij,nj->ni", J1, r))
        else:  # both images' Jacobians and distances in one call each (per point: the same values)
            J = self.cam.pixel_jacobian(np.concatenate((x1, x0)))
            d = _line_distance_px(np.concatenate((h0 @ M.T, h1 @ M)), np.concatenate((h1, h0)), J)
            err = np.maximum(d[:len(x1)], d[len(x1):])
        return err < self.cfg.ransac_threshold_px
