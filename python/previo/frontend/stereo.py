"""Stereo matching of the left camera's features into the right image (optional, e.g. EuRoC cam1).

Each left feature is searched by pyramidal KLT in the right image from the pixel its bearing would have at
a nominal depth (stereo_depth_guess_m), checked forward-backward (right -> left) and against the epipolar
constraint of the calibrated pair: x_1^T E x_0 = 0 with E = [t_10]x R_10 for T_C1C0 = T_C0C1^-1, the
distance of x_1 to the line E x_0 being at most stereo_epipolar_px (in pixels of the right camera).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from previo.frontend.camera_points import CameraPoints, homogeneous
from previo.frontend.config import FrontendConfig


@dataclass
class StereoResult:
    pixels: np.ndarray  # (N, 2) right-image pixels, NaN where unmatched
    normalized: np.ndarray  # (N, 2) right undistorted normalized coordinates, NaN where unmatched
    rejected_fb: int
    rejected_epipolar: int

    @property
    def matched(self) -> np.ndarray:
        return np.isfinite(self.pixels[:, 0])


class StereoMatcher:
    def __init__(self, left: CameraPoints, right: CameraPoints, T_C0C1: np.ndarray, config: FrontendConfig):
        T_C0C1 = np.asarray(T_C0C1, float)
        if T_C0C1.shape != (4, 4) or not np.allclose(T_C0C1[:3, :3].T @ T_C0C1[:3, :3], np.eye(3), atol=1e-6):
            raise ValueError("T_C0C1 must be a 4x4 rigid transform (the right camera's pose in the left camera)")
        self.left, self.right, self.cfg = left, right, config
        T_10 = np.linalg.inv(T_C0C1)
        self.R_10, self.t_10 = T_10[:3, :3], T_10[:3, 3]
        tx = np.array([[0, -self.t_10[2], self.t_10[1]], [self.t_10[2], 0, -self.t_10[0]],
                       [-self.t_10[1], self.t_10[0], 0]])
        self.E = tx @ self.R_10
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, config.klt_iterations, config.klt_epsilon)
        self._klt: dict[str, Any] = {"winSize": (config.klt_window, config.klt_window),
                                     "maxLevel": config.stereo_levels, "criteria": criteria,
                                     "flags": cv2.OPTFLOW_USE_INITIAL_FLOW}

    def match(self, img_left: np.ndarray, img_right: np.ndarray, px_left: np.ndarray, xn_left: np.ndarray) -> StereoResult:
        n = len(px_left)
        px_r = np.full((n, 2), np.nan)
        xn_r = np.full((n, 2), np.nan)
        if n == 0:
            return StereoResult(px_r, xn_r, 0, 0)
        cfg = self.cfg
        P = cfg.stereo_depth_guess_m * homogeneous(xn_left) @ self.R_10.T + self.t_10
        guess = px_left.astype(np.float32).copy()
        front = P[:, 2] > 0.05
        if np.any(front):
            g = self.right.project(P[front])
            inside = self.right.in_image(g)
            guess[np.flatnonzero(front)[inside]] = g[inside]
        p0 = px_left.astype(np.float32)
        cur, st, _ = cv2.calcOpticalFlowPyrLK(img_left, img_right, p0, guess, **self._klt)
        cur = cur.reshape(-1, 2)
        ok = st.ravel().astype(bool) & self.right.in_image(cur, border=1.0)
        idx = np.flatnonzero(ok)
        rejected_fb = rejected_epi = 0
        if len(idx):
            back, st_b, _ = cv2.calcOpticalFlowPyrLK(img_right, img_left, cur[idx], p0[idx].copy(), **self._klt)
            fb = st_b.ravel().astype(bool) & (np.linalg.norm(back.reshape(-1, 2) - p0[idx], axis=1) < cfg.fb_threshold_px)
            rejected_fb = int(np.count_nonzero(~fb))
            idx = idx[fb]
        if len(idx):
            x1 = self.right.pixel_to_normalized(cur[idx])
            lines = homogeneous(xn_left[idx]) @ self.E.T
            dist = np.abs(np.sum(homogeneous(x1) * lines, axis=1)) / np.linalg.norm(lines[:, :2], axis=1)
            epi = dist * self.right.focal <= cfg.stereo_epipolar_px
            rejected_epi = int(np.count_nonzero(~epi))
            idx, x1 = idx[epi], x1[epi]
            px_r[idx] = cur[idx]
            xn_r[idx] = x1
        return StereoResult(px_r, xn_r, rejected_fb, rejected_epi)
