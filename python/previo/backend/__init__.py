"""Back-end (docs/backend.md): factors, manifold least squares (Levenberg-Marquardt with Schur /
structureless landmarks), batch and fixed-lag smoothing, incremental smoothing over the whole run
(docs/incremental_smoothing.md) and `Vio` (the standstill initializer is in previo.init, the layer above,
which starts it).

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
from previo.backend.keyframes import ImuStream, frames_of, pixel_whitening, vision_options
from previo.backend.vio import OnlineEstimate, Vio, VioResult, batch_problem

__all__ = [
    "BiasRandomWalkFactor", "CameraExtrinsics", "FixedLagOptions", "FixedLagSmoother", "FrameRefinement", "ImuFactor",
    "ImuStream", "IncrementalOptions", "IncrementalSmoother", "KeyframeFactor", "KeyframeState", "LossKind", "OnlineEstimate", "PriorFactor", "Problem", "SolveReport",
    "SolveStatus", "SolverOptions", "Vio", "VioResult", "VisionModel", "VisionOptions", "batch_problem",
    "frames_of", "marginal_covariance", "pixel_whitening", "solve", "vision_options",
]
