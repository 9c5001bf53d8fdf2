"""Corner detection with spatial bucketing.

Candidates (FAST with non-maximum suppression, or Shi-Tomasi) are thinned to the best one per
min_distance x min_distance cell, cells next to an existing track are blocked, and each bucket of a
grid_cols x grid_rows grid is filled up to its quota in order of corner response, so that features
cover the image instead of clustering on the most textured patch.
"""

from __future__ import annotations

import cv2
import numpy as np

from previo.frontend.config import FrontendConfig

_NEIGHBOURS = np.array([-1, 0, 1])  # a cell and its neighbours along one axis


class CornerDetector:
    def __init__(self, config: FrontendConfig, resolution: tuple[int, int]):
        self.cfg = config
        self.width, self.height = resolution
        self._fast = cv2.FastFeatureDetector_create(config.fast_threshold, True)  # type: ignore[attr-defined]
        n_cells = config.grid_cols * config.grid_rows
        self.quota = int(np.ceil(config.max_features / n_cells))
        self._occ_shape = (self.height // config.min_distance + 1, self.width // config.min_distance + 1)

    def _bucket_of(self, p: np.ndarray) -> np.ndarray:
        cfg = self.cfg
        col = np.clip(p[:, 0] * cfg.grid_cols // self.width, 0, cfg.grid_cols - 1)
        row = np.clip(p[:, 1] * cfg.grid_rows // self.height, 0, cfg.grid_rows - 1)
        return (row * cfg.grid_cols + col).astype(int)

    def _candidates(self, image: np.ndarray, buckets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Corners (M, 2) float32 and responses (M,) of the given buckets only, best first."""
        cfg = self.cfg
        pts: list[np.ndarray] = []
        resp: list[np.ndarray] = []
        kps_all: list = []  # FAST: the buckets' keypoints, converted in one call after the loop
        origins: list[tuple[int, int]] = []  # each bucket's ROI origin, and its keypoint count
        counts: list[int] = []
        for b in buckets:
            r, c = divmod(int(b), cfg.grid_cols)
            x0, x1 = c * self.width // cfg.grid_cols, (c + 1) * self.width // cfg.grid_cols
            y0, y1 = r * self.height // cfg.grid_rows, (r + 1) * self.height // cfg.grid_rows
            roi = image[y0:y1, x0:x1]
            if cfg.detector == "fast":
                kps = self._fast.detect(roi)
                kps_all.extend(kps)
                origins.append((x0, y0))
                counts.append(len(kps))
            else:
                q = cv2.goodFeaturesToTrack(roi, 4 * self.quota, cfg.gftt_quality, cfg.min_distance)
                if q is not None:
                    pts.append(np.asarray(q).reshape(-1, 2) + np.array((x0, y0), np.float32))
                    resp.append(-np.arange(len(q), dtype=float))  # returned sorted by quality
        if kps_all:  # ROI pixels + the ROI's origin, in float32 as per bucket
            at = np.repeat(np.array(origins, np.float32), counts, axis=0)
            pts.append(np.asarray(cv2.KeyPoint_convert(kps_all)) + at)  # type: ignore[attr-defined]
            resp.append(np.array([k.response for k in kps_all]))
        if not pts:
            return np.zeros((0, 2), np.float32), np.zeros(0)
        all_pts, all_resp = np.concatenate(pts).astype(np.float32), np.concatenate(resp)
        order = np.argsort(-all_resp, kind="stable")
        return all_pts[order], all_resp[order]

    def detect(self, image: np.ndarray, existing: np.ndarray, n_wanted: int) -> np.ndarray:
        """Up to n_wanted new corners (K, 2) float32 away from the `existing` (N, 2) tracks, searched only
        in the buckets below their quota: the emptiest first, as many as have room for twice n_wanted, and
        the other ones only when those fall short (FAST costs per pixel searched)."""
        if n_wanted <= 0:
            return np.zeros((0, 2), np.float32)
        cfg = self.cfg
        existing = np.asarray(existing, np.float32).reshape(-1, 2)
        held = np.bincount(self._bucket_of(existing), minlength=cfg.grid_cols * cfg.grid_rows)
        room = np.maximum(self.quota - held, 0)
        order = np.argsort(-room, kind="stable")
        order = order[room[order] > 0]
        n_first = int(np.searchsorted(np.cumsum(room[order]), 2 * n_wanted)) + 1
        new = self._select(image, existing, order[:n_first], room, n_wanted)
        if len(new) < n_wanted and n_first < len(order):
            more = self._select(image, np.concatenate((existing, new)), order[n_first:], room, n_wanted - len(new))
            new = np.concatenate((new, more))
        return new

    def _select(self, image: np.ndarray, existing: np.ndarray, buckets: np.ndarray, room: np.ndarray,
                n_wanted: int) -> np.ndarray:
        """Corners of `buckets`, best per free occupancy cell, each bucket filled up to its room in
        response order; at most n_wanted."""
        cfg = self.cfg
        pts, _ = self._candidates(image, buckets)
        b = cfg.border_px
        keep = (pts[:, 0] >= b) & (pts[:, 0] <= self.width - 1 - b) & (pts[:, 1] >= b) & (pts[:, 1] <= self.height - 1 - b)
        pts = pts[keep]
        if len(pts) == 0:
            return pts
        md = cfg.min_distance
        # Block the cells of existing tracks and their 8 neighbours.
        blocked = np.zeros(self._occ_shape, bool)
        if len(existing):
            ex = (existing // md).astype(int)
            rows = np.clip(ex[:, 1, None] + _NEIGHBOURS, 0, self._occ_shape[0] - 1)  # (N, 3) each
            cols = np.clip(ex[:, 0, None] + _NEIGHBOURS, 0, self._occ_shape[1] - 1)
            blocked[rows[:, :, None], cols[:, None, :]] = True
        occ = (pts // md).astype(int)
        free = ~blocked[occ[:, 1], occ[:, 0]]
        pts, occ = pts[free], occ[free]
        # Best candidate per occupancy cell (candidates are sorted best first).
        _, first = np.unique(occ[:, 1] * self._occ_shape[1] + occ[:, 0], return_index=True)
        pts = pts[np.sort(first)]
        # Fill each bucket up to its quota in response order.
        cb = self._bucket_of(pts)
        order = np.argsort(cb, kind="stable")
        sorted_b = cb[order]
        rank = np.empty(len(cb), int)
        rank[order] = np.arange(len(cb)) - np.searchsorted(sorted_b, sorted_b, side="left")
        chosen = np.flatnonzero(rank < room[cb])
        return pts[chosen[:n_wanted]]
