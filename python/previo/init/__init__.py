"""Closed-form visual-inertial initialization and resolvability (Martinelli, IROS 2013; docs/martinelli.md).

closed_form / solve_window: every admissible solution of min |Xi X - S|^2 s.t. |G| = g; resolvability:
null space of Xi and the case of Theorem 3; initialize_in_motion: the pipeline's entry point for a start in
motion; refine_window: the visual-inertial MAP over its window that follows it; observability: numerical
rank of the batch information matrix (Theorems 1-2). standstill: the IMU at rest and the standstill
initializer; gravity: the attitude from gravity with the one yaw convention (docs/conventions.md).
"""

from previo._core import (
    ClosedFormResult,
    ClosedFormSolution,
    InitWindow,
    Resolvability,
    init_build_xi,
)
from previo.backend.standstill import (
    StandstillResult,
    detect_standstill,
    interval_at_rest,
    is_standstill,
    median_disparity,
    standstill_init,
)
from previo.geometry.gravity import gravity_aligned_rotation, yaw_alignment
from previo.init.closed_form import closed_form, resolvability, solve_window
from previo.init.in_motion import InitStatus, InMotionInit, initialize_in_motion
from previo.init.refine import WindowRefinement, gauge_prior, refine_window
from previo.init.window import (
    camera_transform,
    window_from_measurements,
    window_from_trajectory,
)

build_xi = init_build_xi

__all__ = [
    "ClosedFormResult", "ClosedFormSolution", "InMotionInit", "InitStatus", "InitWindow", "Resolvability",
    "StandstillResult", "WindowRefinement", "build_xi", "camera_transform", "closed_form",
    "detect_standstill", "gauge_prior", "gravity_aligned_rotation", "initialize_in_motion",
    "interval_at_rest", "is_standstill", "median_disparity", "refine_window", "resolvability", "solve_window",
    "standstill_init", "window_from_measurements", "window_from_trajectory", "yaw_alignment",
]
