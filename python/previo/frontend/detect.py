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


class CornerDetector:
    def __init__(self, config: FrontendConfig, resolution: tuple[int, int]):
        self.cfg = config
        self.width, self.height = resolution
        self._fast = cv2.FastFeatureDetector_create(config.fast_threshold, True)
        n_cells = config.grid_cols * config.grid_rows
        self.quota = int(np.ceil(config.max_features / n_cells))
        self._occ_shape = (self.height // config.min_distance + 1, self.width // config.min_distance + 1)

    def _candidates(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Corner positions (M, 2) float32 and responses (M,), best first."""
        if self.cfg.detector == "fast":
            kps = self._fast.detect(image)
            if not kps:
                return np.zeros((0, 2), np.float32), np.zeros(0)
            pts = np.array([k.pt for k in kps], np.float32)
            resp = np.array([k.response for k in kps])
            order = np.argsort(-resp, kind="stable")
            return pts[order], resp[order]
        c = cv2.goodFeaturesToTrack(image, 4 * self.cfg.max_features, self.cfg.gftt_quality, self.cfg.min_distance)
        if c is None:
            return np.zeros((0, 2), np.float32), np.zeros(0)
        pts = c.reshape(-1, 2).astype(np.float32)
        return pts, -np.arange(len(pts), dtype=float)  # returned sorted by quality

    def detect(self, image: np.ndarray, existing: np.ndarray, n_wanted: int) -> np.ndarray:
        """Up to n_wanted new corners (K, 2) float32 away from the `existing` (N, 2) tracks."""
        if n_wanted <= 0:
            return np.zeros((0, 2), np.float32)
        cfg = self.cfg
        pts, _ = self._candidates(image)
        b = cfg.border_px
        keep = (pts[:, 0] >= b) & (pts[:, 0] <= self.width - 1 - b) & (pts[:, 1] >= b) & (pts[:, 1] <= self.height - 1 - b)
        pts = pts[keep]
        if len(pts) == 0:
            return pts
        md = cfg.min_distance
        # Block the cells of existing tracks and their 8 neighbours.
        blocked = np.zeros(self._occ_shape, bool)
        if len(existing):
            ex = (np.asarray(existing) // md).astype(int)
            ex[:, 0] = np.clip(ex[:, 0], 0, self._occ_shape[1] - 1)
            ex[:, 1] = np.clip(ex[:, 1], 0, self._occ_shape[0] - 1)
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    blocked[np.clip(ex[:, 1] + dy, 0, self._occ_shape[0] - 1),
                            np.clip(ex[:, 0] + dx, 0, self._occ_shape[1] - 1)] = True
        occ = (pts // md).astype(int)
        free = ~blocked[occ[:, 1], occ[:, 0]]
        pts, occ = pts[free], occ[free]
        # Best candidate per occupancy cell (candidates are sorted best first).
        _, first = np.unique(occ[:, 1] * self._occ_shape[1] + occ[:, 0], return_index=True)
        first.sort()
        pts = pts[first]
        # Fill each bucket up to its quota, minus the tracks it already holds.
        bw, bh = self.width / cfg.grid_cols, self.height / cfg.grid_rows

        def bucket(p):
            return (np.minimum(p[:, 1] // bh, cfg.grid_rows - 1) * cfg.grid_cols
                    + np.minimum(p[:, 0] // bw, cfg.grid_cols - 1)).astype(int)

        held = np.bincount(bucket(np.asarray(existing).reshape(-1, 2)), minlength=cfg.grid_cols * cfg.grid_rows)
        cb = bucket(pts)
        # Rank of each candidate within its bucket, in response order.
        order = np.argsort(cb, kind="stable")
        sorted_b = cb[order]
        starts = np.searchsorted(sorted_b, sorted_b, side="left")
        rank = np.empty(len(cb), int)
        rank[order] = np.arange(len(cb)) - starts
        room = np.maximum(self.quota - held, 0)
        chosen = np.flatnonzero(rank < room[cb])
        return pts[chosen[:n_wanted]]
