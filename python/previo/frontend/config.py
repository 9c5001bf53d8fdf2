"""Front-end settings with their defaults (documented in docs/frontend.md)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from previo.datasets.errors import short_repr


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@dataclass
class FrontendConfig:
    # Detection: FAST corners (or Shi-Tomasi, "gftt"), at most `max_features` tracks, spread by a
    # grid_cols x grid_rows bucket grid with an equal quota per bucket, `min_distance` px apart.
    max_features: int = 150
    grid_cols: int = 8
    grid_rows: int = 5
    min_distance: int = 20
    detector: str = "fast"
    fast_threshold: int = 15
    gftt_quality: float = 0.01
    border_px: int = 10
    redetect_min_missing: int = 10  # detect when at least this many tracks are missing
    # Pyramidal KLT and the forward-backward check.
    klt_window: int = 11
    klt_levels: int = 4  # pyramid levels above the base without a rotation hint
    gyro_levels: int = 2  # with a rotation hint (the gyro prediction leaves the translation parallax)
    klt_iterations: int = 30
    klt_epsilon: float = 0.01
    fb_threshold_px: float = 0.5
    fb_levels: int = 0  # pyramid levels above the base of the backward pass when a rotation hint was given
    # RANSAC on undistorted normalized points: fundamental matrix, or a homography when the
    # (rotation-compensated) median flow is below `low_parallax_px` (standstill, pure rotation).
    ransac_threshold_px: float = 1.0
    ransac_confidence: float = 0.999
    low_parallax_px: float = 1.0
    min_ransac_points: int = 10
    # Keyframe selection: rotation-compensated median parallax, fraction of the last keyframe's tracks
    # still alive, time since the last keyframe.
    kf_min_parallax_px: float = 20.0
    kf_min_tracked_ratio: float = 0.5
    kf_max_interval_s: float = 0.5
    # Stereo (when a right camera is given): KLT from the bearing at a nominal depth, epipolar check.
    stereo_depth_guess_m: float = 3.0
    stereo_levels: int = 2  # pyramid levels above the base (the depth guess leaves tens of pixels at most)
    stereo_epipolar_px: float = 1.0
    # Unusable frames: intensity std below this is "black"; a frame identical to the previous one is
    # "frozen"; both are skipped and the next good frame is tracked from the last good one, unless the
    # gap exceeds `max_gap_s`, after which all tracks are reset. A frame interval above
    # `gap_factor` times the nominal one is reported as a "gap" (dropped frames).
    black_std: float = 3.0
    max_gap_s: float = 0.5
    gap_factor: float = 1.5
    # Re-observation of old landmarks (needs a camera pose per frame): tracks are triangulated at keyframes
    # once their rays are `triangulate_min_deg` apart; points no live track covers are reprojected, one
    # candidate per free `reobserve_cell_px` cell, best viewed first, at most `reobserve_max_search` per
    # frame, aligned on `reobserve_levels` pyramid levels above the base and accepted by zero-mean NCC.
    reobserve: bool = False
    triangulate_min_deg: float = 3.0
    reobserve_cell_px: int = 24
    reobserve_max_search: int = 40
    reobserve_levels: int = 2
    reobserve_min_ncc: float = 0.93
    reobserve_min_texture: float = 4.0
    reobserve_max_angle_deg: float = 40.0
    reobserve_max_shift_px: float = 6.0
    reobserve_max_failed: int = 10
    reobserve_max_points: int = 5000  # map size at most (the most re-found, then the newest, are kept)
    # KLT's initial guess: "gyro" (the rotation hint, points at infinity) or "image" (sparse image alignment
    # on the tracked map points from the rotation hint; needs reobserve and poses, else falls back to gyro).
    motion_prior: str = "gyro"

    def __post_init__(self):
        # Integer ranges (inclusive): beyond them a setting has no meaning or makes the front-end allocate
        # or loop without bound (a 10000 x 10000 grid took minutes and GBs).
        int_ranges = {"max_features": (1, 100_000), "grid_cols": (1, 100), "grid_rows": (1, 100),
                      "min_distance": (1, 1000), "klt_window": (1, 101), "klt_iterations": (1, 1000),
                      "min_ransac_points": (1, 100_000), "fast_threshold": (1, 255), "klt_levels": (0, 10),
                      "gyro_levels": (0, 10), "fb_levels": (0, 10), "stereo_levels": (0, 10), "border_px": (0, 1000),
                      "redetect_min_missing": (0, 100_000), "reobserve_cell_px": (1, 1000),
                      "reobserve_max_search": (1, 10_000), "reobserve_max_points": (1, 1_000_000),
                      "reobserve_levels": (0, 10), "reobserve_max_failed": (0, 1000)}
        for name, (lo, hi) in int_ranges.items():
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
                raise ValueError(f"FrontendConfig.{name} must be an integer in [{lo}, {hi}], got {short_repr(v)}")
        if self.klt_window % 2 == 0:
            raise ValueError(f"FrontendConfig.klt_window must be odd, got {self.klt_window}")
        for name in ("gftt_quality", "klt_epsilon", "fb_threshold_px", "ransac_threshold_px", "kf_max_interval_s",
                     "max_gap_s", "gap_factor", "stereo_depth_guess_m", "stereo_epipolar_px", "triangulate_min_deg",
                     "reobserve_max_shift_px"):
            v = getattr(self, name)
            if not (_number(v) and 0 < v < math.inf):
                raise ValueError(f"FrontendConfig.{name} must be finite and > 0, got {short_repr(v)}")
        for name in ("low_parallax_px", "kf_min_parallax_px", "black_std", "reobserve_min_texture"):
            v = getattr(self, name)
            if not (_number(v) and 0 <= v < math.inf):
                raise ValueError(f"FrontendConfig.{name} must be finite and >= 0, got {short_repr(v)}")
        for name in ("ransac_confidence", "kf_min_tracked_ratio"):
            v = getattr(self, name)
            if not (_number(v) and 0 < v < 1):
                raise ValueError(f"FrontendConfig.{name} must be in (0, 1), got {short_repr(v)}")
        if type(self.reobserve) is not bool:
            raise ValueError(f"FrontendConfig.reobserve must be true or false, got {short_repr(self.reobserve)}")
        if not (_number(self.reobserve_min_ncc) and -1 < self.reobserve_min_ncc < 1):
            raise ValueError(f"FrontendConfig.reobserve_min_ncc must be in (-1, 1), got {short_repr(self.reobserve_min_ncc)}")
        if not (_number(self.reobserve_max_angle_deg) and 0 < self.reobserve_max_angle_deg < 90):
            raise ValueError("FrontendConfig.reobserve_max_angle_deg must be in (0, 90), got "
                             f"{short_repr(self.reobserve_max_angle_deg)}")
        if self.motion_prior not in ("gyro", "image"):
            raise ValueError(f"FrontendConfig.motion_prior must be 'gyro' or 'image', got {short_repr(self.motion_prior)}")
        if self.detector not in ("fast", "gftt"):
            raise ValueError(f"FrontendConfig.detector must be 'fast' or 'gftt', got {short_repr(self.detector)}")

    @classmethod
    def from_dict(cls, d: dict, source: str = "front-end config") -> FrontendConfig:
        """From a mapping (e.g. the `frontend:` section of a YAML config); unknown keys are errors."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"{source}: unknown front-end setting(s) {unknown}; known: {sorted(known)}")
        try:
            return cls(**d)
        except ValueError as e:
            raise ValueError(f"{source}: {e}") from None

    def to_dict(self) -> dict:
        return asdict(self)
