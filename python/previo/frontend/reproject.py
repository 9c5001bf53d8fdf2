"""Re-observation of map points in a new frame (SVO's reprojection and feature alignment; docs/frontend.md,
Re-observation).

The points that no live track covers are projected with the frame's pose; those behind the camera (depth
below 0.1 m), outside the image (with a patch-sized margin), or seen at more than reobserve_max_angle_deg
from their reference view are skipped. The rest compete for the cells of a reobserve_cell_px grid whose
cells hold no live track: one candidate per cell, the best viewed (smallest angle to the reference view)
first, and at most reobserve_max_search (and twice the room left below max_features) per frame, so the
alignment work per frame is bounded however large the map grows. Each candidate is aligned
(patch_align.py) at its search level, where that fails once more from the result one level up (when
that converged), and accepted when it converged with a zero-mean NCC of at least reobserve_min_ncc, within
reobserve_max_shift_px of its projection.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from previo.frontend.map_points import LandmarkMap
from previo.frontend.patch_align import (
    PATCH,
    PyramidAtlas,
    Templates,
    affine_warps,
    align,
    search_levels,
    warped_templates,
)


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

    def candidates(self, lmap: LandmarkMap, R_WC: np.ndarray, p_WC: np.ndarray, live_ids: np.ndarray,
                   live_px: np.ndarray, max_levels: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """At most n map rows to search and their predicted pixels, best viewed first, one per free grid cell."""
        if len(lmap) == 0:
            return np.zeros(0, np.int64), np.zeros((0, 2))
        live = np.zeros(len(lmap), bool)
        r = lmap.rows(live_ids)
        live[r[r >= 0]] = True
        rows = np.flatnonzero(~live & np.isfinite(lmap.X).all(axis=1))
        # The cheap tests first (each keeps the rows in order, so the order of the tests does not change
        # the result): depth, viewing angle, bearing; the lens model only for the points left.
        d_cur = lmap.X[rows] - p_WC
        Xc = d_cur @ R_WC
        front = Xc[:, 2] > 0.1
        rows, Xc, d_cur = rows[front], Xc[front], d_cur[front]
        d_ref = lmap.X[rows] - lmap.ref_c[rows]
        cos = np.sum(d_cur * d_ref, axis=1) / np.maximum(np.linalg.norm(d_cur, axis=1) * np.linalg.norm(d_ref, axis=1),
                                                       1e-12)
        xn = Xc[:, :2] / Xc[:, 2:]
        keep = (cos >= self._cos_max) & (np.abs(xn).max(axis=1) < 4.0)
        rows, Xc, cos = rows[keep], Xc[keep], cos[keep]
        if len(rows) == 0:
            return rows, np.zeros((0, 2))
        uv = self.cam.project(Xc)
        margin = (0.5 * PATCH + 2) * 2 ** max_levels
        inside = np.isfinite(uv).all(axis=1) & self.cam.in_image(uv, border=margin)
        rows, uv, cos = rows[inside], uv[inside], cos[inside]
        if len(rows) == 0:
            return rows, uv
        c = self.cfg.reobserve_cell_px
        blocked = np.zeros(self._grid, bool)
        if len(live_px):
            lc = np.clip((np.asarray(live_px) // c).astype(int), 0, np.array(self._grid[::-1]) - 1)
            blocked[lc[:, 1], lc[:, 0]] = True
        cell = (uv // c).astype(int)
        free = ~blocked[cell[:, 1], cell[:, 0]]
        rows, uv, cos, cell = rows[free], uv[free], cos[free], cell[free]
        order = np.argsort(-cos, kind="stable")
        _, first = np.unique((cell[order, 1] * self._grid[1] + cell[order, 0]), return_index=True)
        pick = order[np.sort(first)][:n]
        return rows[pick], uv[pick]

    def _align(self, atlas: PyramidAtlas, T: Templates, px, level) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Level-0 pixels, converged mask and NCC of the templates T aligned at the given levels from px."""
        u, conv, score = align(atlas.image, T, atlas.to_atlas(px, level), bounds=atlas.bounds(level))
        return atlas.from_atlas(u, level), conv, score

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
        kfs = [lmap.keyframes[int(k)] for k in lmap.kf[rows]]
        R_ref = np.array([k.R_WC for k in kfs])
        ref_c = lmap.ref_c[rows]
        z_ref = np.einsum("ni,ni->n", lmap.X[rows] - ref_c, R_ref[:, :, 2])
        A = affine_warps(self.cam, R_ref, ref_c, lmap.ref_px[rows], z_ref, R_WC, p_WC)
        ok = np.isfinite(A).all(axis=(1, 2))
        A = np.where(ok[:, None, None], A, np.eye(2))
        ok &= np.abs(np.linalg.det(A)) > 1e-3
        level = search_levels(A, top)
        atlas = atlas_of()
        tiles = lmap.tiles_of(rows)
        # At the search level from the prediction; where that fails, again from the result of a pass one
        # level higher (a larger basin), when there is one. The patches are independent: the pass one level
        # higher runs beside the first (one batch), for every candidate that has a level above.
        sel = np.flatnonzero(ok)
        up = sel[level[sel] < top]
        both = np.concatenate((sel, up))
        lv = np.concatenate((level[sel], level[up] + 1))
        P_both, inside_both = warped_templates(tiles[both], A[both], lv)
        T_both = Templates(P_both, self.cfg.reobserve_min_texture)
        u, conv, score = self._align(atlas, T_both, uv[both], lv)
        conv &= inside_both
        inside = inside_both[: len(sel)]
        pos, hit = uv.copy(), np.zeros(len(rows), bool)
        found = self._accept(u[: len(sel)], conv[: len(sel)], score[: len(sel)], uv[sel])
        pos[sel[found]], hit[sel[found]] = u[: len(sel)][found], True
        # Again only from a converged result one level up: from the prediction the retry would repeat the
        # first pass exactly (each patch's alignment is independent of the batch), and fail again.
        retry = np.flatnonzero(~hit[up] & conv[len(sel):])  # indices into up
        if len(retry):
            again = up[retry]
            start = u[len(sel):][retry]
            j = np.searchsorted(sel, again)  # rows of T for these candidates
            u2, conv2, score2 = self._align(atlas, T_both.subset(j), start, level[again])
            found = self._accept(u2, conv2 & inside[j], score2, uv[again])
            pos[again[found]], hit[again[found]] = u2[found], True
        ok &= hit
        found = np.flatnonzero(ok)[:n_max]
        lmap.n_found[rows[found]] += 1
        failed = rows[~ok]
        lmap.n_failed[failed] += 1
        return Refound(lmap.ids[rows[found]].copy(), pos[found], lmap.n_obs[rows[found]].copy(), len(rows))

    def _accept(self, u: np.ndarray, conv: np.ndarray, score: np.ndarray, predicted: np.ndarray) -> np.ndarray:
        """Converged with a zero-mean NCC of at least reobserve_min_ncc, inside the image, within
        reobserve_max_shift_px of the prediction."""
        conv = conv & (score >= self.cfg.reobserve_min_ncc) & self.cam.in_image(u, border=0.5 * PATCH)
        return conv & (np.linalg.norm(u - predicted, axis=1) <= self.cfg.reobserve_max_shift_px)
