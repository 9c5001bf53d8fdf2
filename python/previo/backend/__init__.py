"""Back-end (docs/backend.md): factors, manifold least squares (Levenberg-Marquardt with Schur /
structureless landmarks), batch and fixed-lag smoothing, incremental smoothing over the whole run
(docs/incremental_smoothing.md), the keyframe loop shared by `Vio` and the pipeline (keyframe_loop.py,
with `make_smoother`, the one place a smoother is built), the IMU-at-rest tests and the standstill
initializer (standstill.py; previo.init, the layer above, starts it) and `Vio`.

The compiled pieces are re-exported from previo._core (C++: previo/graph, previo/imu/imu_factor.h,
bias_factor.h, previo/vision)."""

from previo._core import (
    BiasRandomWalkFactor,
    CameraExtrinsics,
    FixedLagOptions,
    FixedLagSmoother,
    FrameRefinement,
    ImuFactor,
    IncrementalOptions,
    IncrementalSmoother,
    KeyframeFactor,
    KeyframeState,
    LossKind,
    PriorFactor,
    Problem,
    SolveReport,
    SolverOptions,
    SolveStatus,
    VisionModel,
    VisionOptions,
    marginal_covariance,
    solve,
)
from previo.backend.keyframe_loop import (
    KeyframeLoop,
    OnlineEstimate,
    StandstillSettings,
    incremental_options,
    make_smoother,
    smoother_options,
)
from previo.backend.keyframes import ImuStream, frames_of, pixel_whitening, vision_options
from previo.backend.vio import Vio, VioResult, batch_problem

__all__ = [
    "BiasRandomWalkFactor", "CameraExtrinsics", "FixedLagOptions", "FixedLagSmoother", "FrameRefinement", "ImuFactor",
    "ImuStream", "IncrementalOptions", "IncrementalSmoother", "KeyframeFactor", "KeyframeLoop", "KeyframeState",
    "LossKind", "OnlineEstimate", "PriorFactor", "Problem", "SolveReport", "SolveStatus", "SolverOptions",
    "StandstillSettings", "Vio", "VioResult", "VisionModel", "VisionOptions", "batch_problem", "frames_of",
    "incremental_options", "make_smoother", "marginal_covariance", "pixel_whitening", "smoother_options", "solve",
    "vision_options",
]
