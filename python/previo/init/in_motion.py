"""Closed-form initialization for a start in motion (a start without a standstill): `initialize_in_motion` grows a
window of camera frames from a start time until the closed form has a unique admissible solution, and
reports 'standstill' when the IMU says the vehicle is still (the caller then uses its standstill
initializer), 'ambiguous' while two admissible solutions fit equally well, 'insufficient' when the window
is not resolvable (Theorem 3) or too few features are tracked.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from previo import NavState
from previo.backend.standstill import is_standstill
from previo.datasets.imu import ImuData
from previo.geometry.gravity import gravity_aligned_rotation
from previo.init.closed_form import closed_form
from previo.init.robust import robust_solution
from previo.init.window import camera_transform, window_from_measurements


class InitStatus(str, Enum):
    """The outcome of initialize_in_motion (module docstring). A str, so that it prints and serializes as
    its value."""

    UNIQUE = "unique"
    AMBIGUOUS = "ambiguous"
    INSUFFICIENT = "insufficient"
    STANDSTILL = "standstill"

    def __str__(self) -> str:
        return self.value


@dataclass
class InMotionInit:
    """status: an InitStatus; reason: why. When a solution exists (unique or ambiguous, best first):
    t_ns: stamp of the first frame of the window (the time of `state`); gravity, velocity: G and V in the
    body frame at t_ns; state: NavState with R_WB = gravity_aligned_rotation(G) (R_WB G = (0, 0, -g),
    yaw zero as docs/conventions.md defines it; yaw is unobservable), p = 0, v = R_WB V; biases;
    feature_ids and features (body frame at t_ns); frames_used; solutions: every admissible
    previo._core.ClosedFormSolution; resolvability of the last window tried."""

    status: InitStatus
    reason: str
    t_ns: int | None = None
    gravity: np.ndarray | None = None
    velocity: np.ndarray | None = None
    state: NavState | None = None
    bias_acc: np.ndarray | None = None
    bias_gyro: np.ndarray | None = None
    feature_ids: np.ndarray | None = None
    features: np.ndarray | None = None
    frames_used: int = 0
    solutions: list = field(default_factory=list)
    resolvability: object = None

    def __post_init__(self):
        self.status = InitStatus(self.status)  # a value string is accepted; another raises ValueError


def initialize_in_motion(imu: ImuData, frames, calibration=None, t_start_ns: int | None = None, min_frames: int = 4,
                         max_frames: int = 15, gravity: float | None = None, imu_params=None,
                         estimate_acc_bias: bool = False, refine_gyro_bias: bool = False,
                         ambiguity_ratio: float = 4.0, bearing_sigma: float | None = None,
                         pixel_sigma: float = 1.0, bearing_check: bool = True, max_speed: float = 5.0, max_gyro_bias: float = 0.1) -> InMotionInit:
    """imu: ImuData; frames: previo.datasets.Tracks (bearings per frame with track ids); calibration:
    Calibration, 4x4 T_BC or None (identity); t_start_ns: first frame at or after it (default: the first).
    Tries windows of min_frames .. max_frames frames; the features are the tracks seen in every frame of
    the window. 'ambiguous' when a second admissible solution with positive depths has a cost within
    ambiguity_ratio of the best.

    Robust check (docs/martinelli.md section 8): with bearing_sigma [rad] (default pixel_sigma / f_x when
    the calibration has a camera; no check for a bare T_BC or bearing_check=False), a unique solution is refined on the bearing
    angles with outlier rejection (previo.init.robust.robust_solution) and accepted only if it passes the
    sanity check (inliers, depths, bearing RMS, |V| <= max_speed, |b_g| <= max_gyro_bias); otherwise the
    window grows and the last failure is reported as 'insufficient'. The returned state, gravity,
    velocity, gyro bias and features are then the refined ones (inliers only)."""
    if not bearing_check:
        bearing_sigma = None
    elif bearing_sigma is None and getattr(calibration, "camera", None) is not None:
        bearing_sigma = pixel_sigma / calibration.camera.intrinsics[0]
    R_BC, t_BC = camera_transform(calibration)
    g = gravity if gravity is not None else (imu_params.gravity if imu_params is not None else 9.81)
    ft = np.asarray(frames.frame_t_ns, dtype=np.int64)
    start = 0 if t_start_ns is None else int(np.searchsorted(ft, t_start_ns))
    start = max(start, int(np.searchsorted(ft, imu.t_ns[0])))
    if start >= len(ft):
        return InMotionInit(InitStatus.INSUFFICIENT, "no camera frame inside the IMU stream after the start time")
    last = min(start + max_frames, len(ft), int(np.searchsorted(ft, imu.t_ns[-1], side="right")))
    if is_standstill(imu, int(ft[start]), int(ft[last - 1]), g):
        return InMotionInit(InitStatus.STANDSTILL, "the IMU shows no motion over the window: use the standstill initializer",
                            t_ns=int(ft[start]))
    out = InMotionInit(InitStatus.INSUFFICIENT, f"fewer than {min_frames} frames available", t_ns=int(ft[start]))
    for n in range(max(min_frames, 2), last - start + 1):
        obs = [frames[start + j] for j in range(n)]
        ids = obs[0].ids
        for o in obs[1:]:
            ids = np.intersect1d(ids, o.ids)
        if ids.size == 0:
            return InMotionInit(InitStatus.INSUFFICIENT, f"no feature tracked through all {n} frames", t_ns=int(ft[start]),
                                frames_used=n)
        bearings = np.stack([o.bearings[np.searchsorted(o.ids, ids)] for o in obs])
        try:
            res = closed_form(imu, ft[start:start + n], bearings, calibration, g, estimate_acc_bias, refine_gyro_bias)
        except ValueError as e:
            out = InMotionInit(InitStatus.INSUFFICIENT, str(e), t_ns=int(ft[start]), frames_used=n)
            continue
        good = [s for s in res.solutions if s.positive_depths] or list(res.solutions)
        if not good:
            out = InMotionInit(InitStatus.INSUFFICIENT, "no admissible solution", t_ns=int(ft[start]), frames_used=n)
            continue
        best = good[0]
        ambiguous = len(good) > 1 and good[1].cost <= ambiguity_ratio * best.cost + 1e-12
        G, V, bg, F, ids_used = best.G, best.V, best.bias_gyro, best.features, ids
        how = f"unique admissible solution, cost {best.cost:.3g} m^2"
        if bearing_sigma is not None and not ambiguous:
            def make_window(b, n=n, bearings=bearings):
                return window_from_measurements(imu, ft[start:start + n], bearings, g, None, b)

            fit, why = robust_solution(make_window, bearings, [(s.G, s.V) for s in good], R_BC, t_BC, bearing_sigma,
                                       g, best.bias_gyro if refine_gyro_bias else None, max_speed, max_gyro_bias)
            if fit is None:
                out = InMotionInit(InitStatus.INSUFFICIENT, f"{why} over {n} frames, {ids.size} features", t_ns=int(ft[start]),
                                   frames_used=n, solutions=good, resolvability=res.resolvability)
                continue
            G, V, bg, F, ids_used = fit.G, fit.V, fit.bias_gyro, fit.features[fit.inliers], ids[fit.inliers]
            how = (f"unique after the bearing check: {ids_used.size} inliers, bearing RMS "
                   f"{fit.rms_inliers / bearing_sigma:.2f} sigma")
        R = gravity_aligned_rotation(G)
        out = InMotionInit(
            InitStatus.AMBIGUOUS if ambiguous else InitStatus.UNIQUE,
            (f"two admissible solutions with costs {best.cost:.3g} and {good[1].cost:.3g} m^2" if ambiguous else how)
            + f" over {n} frames, {ids.size} features",
            t_ns=int(ft[start]), gravity=np.asarray(G), velocity=np.asarray(V),
            state=NavState(R, np.zeros(3), R @ np.asarray(V)), bias_acc=np.asarray(best.bias_acc),
            bias_gyro=np.asarray(bg), feature_ids=ids_used, features=np.asarray(F),
            frames_used=n, solutions=good, resolvability=res.resolvability)
        if not ambiguous:
            return out
    return out
