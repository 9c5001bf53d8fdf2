"""The front-end's landmark map: 3D points with the reference patch each was taken from (docs/frontend.md,
Re-observation).

A map point is a world point X_W with the keyframe it was created in (that keyframe's time and camera pose
are kept while a point refers to it), its pixel and pyramid level there, its reference patch (a
patch_align.TILE-sized tile of that keyframe's image at every pyramid level), and counts of how often it
was searched and re-found. The front-end adds points it triangulates from its own tracks; a back-end may
replace them with refined estimates (`update_points`) or remove them (`remove`). The id of a point is the
landmark id of the track it came from, so a re-found point continues under its old id.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from previo.frontend.camera_points import homogeneous, row_norms
from previo.frontend.id_index import lookup, sorted_index


def triangulate(R0: np.ndarray, p0: np.ndarray, xn0: np.ndarray, R1: np.ndarray, p1: np.ndarray, xn1: np.ndarray,
                min_angle: float, max_error: float) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint triangulation of bearings xn0 (K, 2) seen from cameras (R0 (K, 3, 3), p0 (K, 3)) and xn1
    from (R1, p1) (one camera). Returns world points (K, 3) and a mask: rays at least min_angle [rad]
    apart, the point in front of both cameras (depth > 0.1 m) and within max_error [rad] of both rays."""
    d0 = np.einsum("kij,kj->ki", R0, homogeneous(xn0))
    d1 = homogeneous(xn1) @ np.asarray(R1).T
    d0 /= row_norms(d0)[:, None]
    d1 /= row_norms(d1)[:, None]
    b = (d0 * d1).sum(axis=1)
    w = p0 - p1
    d, e = (d0 * w).sum(axis=1), (d1 * w).sum(axis=1)
    den = np.maximum(1.0 - b * b, 1e-12)
    s, t = (b * e - d) / den, (e - b * d) / den
    X = 0.5 * (p0 + s[:, None] * d0 + p1 + t[:, None] * d1)
    ok = (b <= np.cos(min_angle)) & (s > 0.1) & (t > 0.1)
    for c, dr in ((p0, d0), (p1, d1)):
        v = X - c
        cos = (v * dr).sum(axis=1) / np.maximum(row_norms(v), 1e-12)
        ok &= cos >= np.cos(max_error)
    return X, ok


@dataclass
class MapKeyframe:
    t_ns: int
    R_WC: np.ndarray  # (3, 3) camera attitude
    p_WC: np.ndarray  # (3,) camera centre


class LandmarkMap:
    """Points as parallel arrays (row per point) with an id -> row index."""

    def __init__(self) -> None:
        self.keyframes: dict[int, MapKeyframe] = {}
        self._next_kf = 0
        self.ids = np.zeros(0, np.int64)
        self.X = np.zeros((0, 3))  # world points
        self.kf = np.zeros(0, np.int64)  # reference keyframe
        self.ref_px = np.zeros((0, 2))  # pixel in the reference keyframe (level-0 coordinates)
        self.ref_level = np.zeros(0, np.int64)  # pyramid level of the reference patch
        self.ref_c = np.zeros((0, 3))  # reference keyframe's camera centre (for the viewing angle)
        self.n_obs = np.zeros(0, np.int64)  # observations of the landmark so far (its track length)
        self.t_first_ns = np.zeros(0, np.int64)  # first observation of the landmark
        self.n_found = np.zeros(0, np.int64)  # re-found by reprojection
        self.n_failed = np.zeros(0, np.int64)  # searched and not found
        # Reference patches (tiles_of) live in slots of a store that grows by doubling and reuses the slots
        # of removed points: adding or dropping points does not copy the 12 KB per point of the others.
        self.slot = np.zeros(0, np.int64)  # each point's slot in the store
        self._store: np.ndarray | None = None  # (capacity, levels, TILE, TILE) float32
        self._free = np.zeros(0, np.int64)  # slots of removed points
        self._index = sorted_index(self.ids)  # for rows

    def __len__(self) -> int:
        return len(self.ids)

    def __contains__(self, lid) -> bool:
        return bool(self.rows([int(lid)])[0] >= 0)

    def add_keyframe(self, t_ns: int, R_WC, p_WC) -> int:
        k = self._next_kf
        self._next_kf += 1
        self.keyframes[k] = MapKeyframe(int(t_ns), np.asarray(R_WC, float), np.asarray(p_WC, float))
        return k

    def add(self, ids, X, kf: int, ref_px, tiles, t_first_ns, n_obs, ref_level=0) -> None:
        """New points (ids not yet in the map) seen in keyframe kf at ref_px, with their reference tiles
        (K, levels, TILE, TILE) (patch_align.reference_tiles)."""
        ids = np.asarray(ids, np.int64).ravel()
        if kf not in self.keyframes:
            raise ValueError(f"LandmarkMap.add: unknown keyframe {kf}")
        dup = ids[self.rows(ids) >= 0].tolist()
        if dup:
            raise ValueError(f"LandmarkMap.add: ids already in the map: {dup[:5]}")
        n = len(ids)
        base = len(self.ids)
        self.ids = np.concatenate((self.ids, ids))
        self.X = np.concatenate((self.X, np.asarray(X, float).reshape(n, 3)))
        self.kf = np.concatenate((self.kf, np.full(n, kf, np.int64)))
        self.ref_px = np.concatenate((self.ref_px, np.asarray(ref_px, float).reshape(n, 2)))
        self.ref_level = np.concatenate((self.ref_level, np.broadcast_to(np.asarray(ref_level, np.int64), (n,))))
        self.t_first_ns = np.concatenate((self.t_first_ns, np.broadcast_to(np.asarray(t_first_ns, np.int64), (n,))))
        self.ref_c = np.concatenate((self.ref_c, np.repeat(self.keyframes[kf].p_WC[None], n, 0)))
        self.n_obs = np.concatenate((self.n_obs, np.broadcast_to(np.asarray(n_obs, np.int64), (n,))))
        self.n_found = np.concatenate((self.n_found, np.zeros(n, np.int64)))
        self.n_failed = np.concatenate((self.n_failed, np.zeros(n, np.int64)))
        self.slot = np.concatenate((self.slot, self._slots(n, np.asarray(tiles).shape[1:])))
        assert self._store is not None  # _slots made room
        self._store[self.slot[base:]] = tiles
        self._index = sorted_index(self.ids)

    def _slots(self, n: int, tile_shape: tuple) -> np.ndarray:
        """n free slots of the tile store (removed points' first), growing it when needed."""
        reuse, self._free = self._free[:n], self._free[n:]
        used = len(self.slot) + len(self._free) + len(reuse)  # slots handed out so far
        fresh = np.arange(used, used + n - len(reuse))
        cap = 0 if self._store is None else len(self._store)
        if used + len(fresh) > cap:
            grown = np.empty((max(2 * cap, used + len(fresh), 64),) + tuple(tile_shape), np.float32)
            if self._store is not None:
                grown[:cap] = self._store
            self._store = grown
        return np.concatenate((reuse, fresh)).astype(np.int64)

    def tiles_of(self, rows) -> np.ndarray:
        """Reference tiles (K, levels, TILE, TILE) float32 of the points in rows."""
        assert self._store is not None
        return self._store[self.slot[rows]]

    def rows(self, ids) -> np.ndarray:
        """Row of each id, -1 where the id is not in the map."""
        return lookup(self._index, ids)

    def update_points(self, ids, X) -> int:
        """Replace the 3D points of known ids (e.g. by the back-end's refined estimates); unknown ids and
        non-finite points are ignored. Returns the number updated."""
        X = np.asarray(X, float).reshape(-1, 3)
        r = self.rows(ids)
        ok = (r >= 0) & np.isfinite(X).all(axis=1)
        self.X[r[ok]] = X[ok]
        return int(np.count_nonzero(ok))

    def remove(self, ids) -> None:
        r = self.rows(ids)
        self._keep(~np.isin(np.arange(len(self.ids)), r[r >= 0]))

    def prune(self, max_failed: int) -> None:
        """Drop points searched without success more than max_failed times beyond twice their successes
        (a point that left the scene or whose patch no longer matches)."""
        bad = self.n_failed > max_failed + 2 * self.n_found
        if np.any(bad):
            self._keep(~bad)

    def cap(self, max_points: int) -> None:
        """Keep at most max_points: the ones re-found most often, then the newest (a point's tiles take
        12 KB; a map that only grows would hold every landmark of a long run)."""
        if len(self.ids) > max_points:
            order = np.lexsort((np.arange(len(self.ids)), self.n_found))[::-1]
            keep = np.zeros(len(self.ids), bool)
            keep[order[:max_points]] = True
            self._keep(keep)

    def _keep(self, keep: np.ndarray) -> None:
        self._free = np.concatenate((self._free, self.slot[~keep]))
        for name in ("ids", "X", "kf", "ref_px", "ref_level", "ref_c", "n_obs", "t_first_ns", "n_found",
                     "n_failed", "slot"):
            setattr(self, name, getattr(self, name)[keep])
        self._index = sorted_index(self.ids)
        used = set(np.unique(self.kf).tolist())
        for k in [k for k in self.keyframes if k not in used]:
            del self.keyframes[k]
