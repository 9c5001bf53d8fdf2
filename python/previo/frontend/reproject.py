"""Re-observation of map points in a new frame (SVO's reprojection and feature alignment; docs/frontend.md,
Re-observation).

The points that no live track covers are projected with the frame's pose; those behind the camera (depth
below 0.1 m), outside the image (with a patch-sized margin), or seen at more than reobserve_max_angle_deg
from their reference view are skipped. The rest compete for the cells of a reobserve_cell_px grid whose
cells hold no live track: one candidate per cell, the best viewed (smallest angle to the reference view)
first, and at most reobserve_max_search (and twice the room left below max_features) per frame, so the
alignment work per frame is bounded however large the map grows. The tests before and after the projection
with the lens model (which stays here, in the camera model) are compiled: previo._core.map_points_in_view
and pick_one_per_cell (previo/vision/map_candidates.h). The candidates' reference pixels and two
neighbours each are projected on the points' fronto-parallel planes (neighbour_pixels); the search itself is compiled (previo._core.search_map_points, previo/vision/map_search.h):
each candidate's patch warp, search level and template, its alignment at that level, where that fails
once more from the result one level up (when that converged), and acceptance when it converged with a
zero-mean NCC of at least reobserve_min_ncc, within reobserve_max_shift_px of its projection.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from previo._core import map_points_in_view, patch_plane_points, pick_one_per_cell, search_map_points
from previo.frontend.map_points import LandmarkMap
from previo.frontend.patch_align import PATCH, PyramidAtlas

WARP_STEP_PX = 4.0  # the neighbours of a reference pixel whose projections give its patch's affine warp


@dataclass
class Refound:
    ids: np.ndarray  # (M,) landmark ids found
    pixels: np.ndarray  # (M, 2) their aligned pixels
    n_obs: np.ndarray  # (M,) their observations before this frame
    searched: int  # candidates aligned


def _empty() -> Refound:
    return Refound(np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros(0, np.int64), 0)


class Reprojector:
    def __init__(self, cam, config):
        self.cam, self.cfg = cam, config
        w, h = cam.resolution
        c = config.reobserve_cell_px
        self._grid = (h // c + 1, w // c + 1)
        self._cos_max = np.cos(np.deg2rad(config.reobserve_max_angle_deg))
        self._size = (int(w), int(h))

    def candidates(self, lmap: LandmarkMap, R_WC: np.ndarray, p_WC: np.ndarray, live_ids: np.ndarray,
                   live_px: np.ndarray, max_levels: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """At most n map rows to search and their predicted pixels, best viewed first, one per free grid cell."""
        if len(lmap) == 0:
            return np.zeros(0, np.int64), np.zeros((0, 2))
        live = np.zeros(len(lmap), bool)
        r = lmap.rows(live_ids)
        live[r[r >= 0]] = True
        # Depth, viewing angle and bearing in C++ (map_candidates.h), the lens model here, then the cells.
        rows, Xc, cos = map_points_in_view(lmap.X, lmap.ref_c, live, R_WC, p_WC, self._cos_max)
        if len(rows) == 0:
            return rows, np.zeros((0, 2))
        uv = self.cam.project(Xc)
        margin = (0.5 * PATCH + 2) * 2 ** max_levels
        pick = pick_one_per_cell(uv, cos, np.asarray(live_px, np.float64).reshape(-1, 2), self.cfg.reobserve_cell_px,
                                 self._grid[0], self._grid[1], self._size, margin, n)
        return rows[pick], uv[pick]

    def find(self, lmap: LandmarkMap, atlas_of: Callable[[], PyramidAtlas], R_WC: np.ndarray, p_WC: np.ndarray,
             live_ids: np.ndarray, live_px: np.ndarray, n_max: int) -> Refound:
        """Map points re-found in the image at the pose (R_WC, p_WC), at most n_max; atlas_of() returns the
        image's pyramid (reobserve_levels above the base; built only when there is a candidate)."""
        if n_max <= 0 or len(lmap) == 0:
            return _empty()
        top = self.cfg.reobserve_levels
        # Twice the room: most candidates are found (96 % on the figure-eight of docs/frontend.md).
        n_search = min(self.cfg.reobserve_max_search, 2 * n_max)
        rows, uv = self.candidates(lmap, R_WC, p_WC, live_ids, live_px, top, n_search)
        if len(rows) == 0:
            return _empty()
        R_ref = np.array([lmap.keyframes[int(k)].R_WC for k in lmap.kf[rows]])
        nb = neighbour_pixels(self.cam, lmap.X[rows], R_ref, lmap.ref_c[rows], lmap.ref_px[rows], R_WC, p_WC)
        atlas = atlas_of()
        cfg = self.cfg
        hit, pos = search_map_points(atlas.levels(), lmap.tiles_of(rows), nb, uv, self._size, top, WARP_STEP_PX, cfg.reobserve_min_texture, cfg.reobserve_min_ncc,
                                     cfg.reobserve_max_shift_px)
        found = np.flatnonzero(hit)[:n_max]
        lmap.n_found[rows[found]] += 1
        lmap.n_failed[rows[~hit]] += 1
        return Refound(lmap.ids[rows[found]].copy(), pos[found], lmap.n_obs[rows[found]].copy(), len(rows))


def neighbour_pixels(cam, X_W: np.ndarray, R_ref: np.ndarray, ref_c: np.ndarray, ref_px: np.ndarray, R_cur: np.ndarray,
                     p_cur: np.ndarray, step: float = WARP_STEP_PX) -> np.ndarray:
    """(K, 3, 2): the pixels in the current camera of each reference pixel and of its neighbours `step` px
    to the right and below, back-projected to the point's depth in the reference camera (on the plane
    through X_W parallel to the reference image plane: SVO's fronto-parallel approximation; R_ref (K, 3, 3),
    ref_c (K, 3): the reference cameras' attitudes and centres); NaN where a neighbour falls behind the
    current camera. Their differences / step are the patch's affine warp. The lens model here, the
    geometry in C++ (patch_plane_points)."""
    K = len(ref_px)
    xn = cam.pixel_to_normalized(np.concatenate((ref_px, ref_px + (step, 0.0), ref_px + (0.0, step))))
    P = patch_plane_points(X_W, R_ref, ref_c, xn, R_cur, p_cur).reshape(3 * K, 3)
    front = P[:, 2] > 1e-3
    uv = np.empty((3 * K, 2))
    uv.fill(np.nan)
    if front.any():
        uv[front] = cam.project(P[front])
    return uv.reshape(K, 3, 2)
