"""Simulated tracks with landmark identity over the whole run: every observation of one simulated point
gets that point's index as its landmark id (a front-end that recognizes a point when it sees it again,
docs/incremental_smoothing.md), instead of a new id per feature track."""

from __future__ import annotations

import numpy as np

from previo.datasets.tracks import Landmarks, Tracks


def one_id_per_point(tracks: Tracks, landmarks: Landmarks, points: np.ndarray) -> Tracks:
    """`tracks` relabelled: each track takes the index in `points` (P, 3) of its simulated point
    (`landmarks`: the dataset's track_id -> p_W); a second view of a point in one frame is dropped."""
    points = np.asarray(points, float)
    nearest = np.argmin(((landmarks.p_W[:, None, :] - points[None]) ** 2).sum(-1), axis=1)
    point_of = dict(zip(landmarks.track_id.tolist(), nearest.tolist(), strict=True))
    ids = np.array([point_of[int(t)] for t in tracks.track_id], dtype=np.int64)
    order = np.lexsort((ids, tracks.frame))
    first = np.r_[True, (np.diff(tracks.frame[order]) != 0) | (np.diff(ids[order]) != 0)]
    keep = np.sort(order[first])
    keep = keep[np.lexsort((ids[keep], tracks.frame[keep]))]
    return Tracks(tracks.frame_t_ns, tracks.frame[keep], ids[keep], tracks.xn[keep], tracks.uv[keep],
                  None if tracks.outlier is None else tracks.outlier[keep], tracks.bearing[keep])
