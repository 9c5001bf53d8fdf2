"""Ground truth for a front-end run on rendered images: each track's 3D surface point and its error.

A track is anchored at its first observation: the 3D point of the room's surface seen at that pixel
(Renderer.surface_points, with the true pose). At every later observation the true pixel is that point's
projection with the true pose (Renderer.project), and the track's error is the distance to the tracked
pixel. Errors therefore measure tracking drift and outliers, not the detector's corner localization.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class TrackAccuracy:
    """errors [px] and the track length at each observation after the first (age = observations so far,
    >= 2), the final length of every track, and observations whose surface point left the view (should
    have been lost; counted as outliers)."""

    errors: np.ndarray
    ages: np.ndarray
    track_lengths: np.ndarray
    invisible: int

    def outlier_rate(self, threshold_px: float = 3.0) -> float:
        n = len(self.errors) + self.invisible
        return float((np.count_nonzero(self.errors > threshold_px) + self.invisible) / max(n, 1))

    def median_error(self, max_age: int | None = None) -> float:
        e = self.errors if max_age is None else self.errors[self.ages <= max_age]
        return float(np.median(e)) if len(e) else float("nan")

    def percentile(self, q: float) -> float:
        return float(np.percentile(self.errors, q)) if len(self.errors) else float("nan")


def track_accuracy(renderer, R_WB: np.ndarray, p_WB: np.ndarray, frames) -> TrackAccuracy:
    """frames: the front-end's FrameTracks in order, R_WB (N, 3, 3) and p_WB (N, 3) the true body poses
    at the same frames."""
    anchors: dict[int, np.ndarray] = {}
    errors, ages, invisible = [], [], 0
    lengths: dict[int, int] = {}
    for R, p, fr in zip(R_WB, p_WB, frames):
        if len(fr.ids) == 0:
            continue
        new = [i for i, lid in enumerate(fr.ids) if int(lid) not in anchors]
        if new:
            X = renderer.surface_points(R, p, fr.pixels[new])
            anchors.update({int(fr.ids[i]): x for i, x in zip(new, X)})
        X = np.array([anchors[int(lid)] for lid in fr.ids])
        uv, visible = renderer.project(R, p, X)
        old = fr.track_lengths > 1
        invisible += int(np.count_nonzero(old & ~visible))
        ok = old & visible
        errors.append(np.linalg.norm(uv[ok] - fr.pixels[ok], axis=1))
        ages.append(fr.track_lengths[ok])
        lengths.update({int(lid): int(n) for lid, n in zip(fr.ids, fr.track_lengths)})
    cat = lambda xs, dt: np.concatenate(xs) if xs else np.zeros(0, dt)
    return TrackAccuracy(cat(errors, float), cat(ages, int), np.array(list(lengths.values()), int), invisible)
