"""Keyframe selection: parallax, track loss, time.

A frame becomes a keyframe when (in this order of reasons) it is the first one or follows a reset, when
fewer than kf_min_tracked_ratio of the last keyframe's tracks are still alive, when the median parallax
of the tracks shared with the last keyframe reaches kf_min_parallax_px, or when kf_max_interval_s has
passed. Parallax is rotation-compensated when every frame since the keyframe carried a rotation hint
(only translation makes parallax that triangulates), else it is the raw displacement.
"""

from __future__ import annotations

import numpy as np

from previo.frontend.camera_points import homogeneous, median, row_norms
from previo.frontend.config import FrontendConfig
from previo.frontend.id_index import lookup, sorted_index


def _shared(order: np.ndarray, sorted_ids: np.ndarray, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices (into the keyframe's ids, into ids) of the ids both hold, in increasing id order: what
    np.intersect1d(kf_ids, ids, assume_unique=True, return_indices=True) returns, from the keyframe's
    argsort `order` and sorted ids."""
    found = lookup(sorted_index(ids), sorted_ids)
    hit = found >= 0
    return order[hit], found[hit]


class KeyframeSelector:
    def __init__(self, config: FrontendConfig, focal: float):
        self.cfg = config
        self.focal = focal
        self._t: int | None = None
        self._ids = np.zeros(0, np.int64)
        self._xn = np.zeros((0, 2))
        self._R_kf_cur: np.ndarray | None = np.eye(3)
        self._sorted, self._order = sorted_index(self._ids)  # for _shared

    def add_rotation(self, R_prev_cur) -> None:
        """Accumulate R_{C_kf C_cur} frame by frame; None (no hint) disables compensation until the next keyframe."""
        if R_prev_cur is None or self._R_kf_cur is None:
            self._R_kf_cur = None
        else:
            self._R_kf_cur = self._R_kf_cur @ R_prev_cur

    def parallax(self, ids: np.ndarray, xn: np.ndarray) -> tuple[float, float]:
        """(median parallax [px], fraction of the keyframe's tracks still alive)."""
        i_kf, i_cur = _shared(self._order, self._sorted, ids)
        ratio = len(i_kf) / len(self._ids) if len(self._ids) else 1.0  # a featureless keyframe loses nothing
        if len(i_kf) == 0:
            return 0.0, ratio
        ref = self._xn[i_kf]
        if self._R_kf_cur is not None:
            b = homogeneous(ref) @ self._R_kf_cur
            front = b[:, 2] > 1e-6
            ref = np.where(front[:, None], b[:, :2] / np.where(front, b[:, 2], 1.0)[:, None], ref)
        return self.focal * median(row_norms(xn[i_cur] - ref)), ratio

    def decide(self, t_ns: int, ids: np.ndarray, xn: np.ndarray, reset: bool) -> tuple[bool, str, float]:
        """(is_keyframe, reason, parallax_px) for the current frame's tracks."""
        cfg = self.cfg
        if self._t is None or reset:
            reason, par = ("reset" if reset else "first"), 0.0
        else:
            par, ratio = self.parallax(ids, xn)
            if ratio < cfg.kf_min_tracked_ratio:
                reason = "track_loss"
            elif par >= cfg.kf_min_parallax_px:
                reason = "parallax"
            elif (t_ns - self._t) * 1e-9 >= cfg.kf_max_interval_s:
                reason = "time"
            else:
                return False, "", par
        self._t, self._ids, self._xn, self._R_kf_cur = t_ns, ids.copy(), xn.copy(), np.eye(3)
        self._sorted, self._order = sorted_index(self._ids)
        return True, reason, par
