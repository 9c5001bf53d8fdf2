"""`Vio`: IMU samples and frames of feature tracks in, keyframe states out, through the back-end's keyframe
loop (previo.backend.keyframe_loop); `batch_problem` builds the whole-sequence MAP problem."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from previo._core import (
    BiasRandomWalkFactor,
    ImuFactor,
    KeyframeState,
    PriorFactor,
    Problem,
)
from previo.backend.keyframe_loop import KeyframeLoop, OnlineEstimate, incremental_options, smoother_options
from previo.backend.keyframes import (
    ImuStream,
    frames_of,
    pixel_whitening,
    vision_options,
)
from previo.datasets.trajectory import Trajectory
from previo.geometry.rotations import rot_to_quat


@dataclass
class VioResult:
    t_ns: np.ndarray                      # keyframe stamps
    states: list                          # KeyframeState per keyframe (fixed-lag smoothed)
    causal_states: list                   # estimate right after the update that added the keyframe
    update_time_s: np.ndarray             # wall time of each add_keyframe (solve + marginalization)
    reports: list = field(default_factory=list)
    resets: int = 0
    # 15x15 marginal covariance of the last keyframe; None when the final window's information matrix is
    # singular (a degenerate window: the estimates are still returned, without a covariance).
    latest_covariance: np.ndarray | None = None

    def trajectory(self, causal: bool = False) -> Trajectory:
        xs = self.causal_states if causal else self.states
        return Trajectory(self.t_ns, np.array([x.p for x in xs]), rot_to_quat(np.array([x.R for x in xs])),
                           np.array([x.v for x in xs]), np.array([x.bias_gyro for x in xs]),
                           np.array([x.bias_acc for x in xs]))


class Vio:
    """Visual-inertial odometry back-end over keyframes.

    imu_params: previo.ImuParams; T_BC: 4x4 camera pose in the body frame; pixel_sigma / focal: the
    measurement noise in normalized coordinates; window: keyframes in the fixed-lag window; model:
    "structureless" (Forster section VI) or "landmark"; loss: "cauchy", "huber" or "none" (threshold in
    sigmas); keyframe_every: use every k-th frame as a keyframe; camera: a previo.datasets.CameraModel
    whose distortion turns the pixel noise into per-observation whitening (pixel_whitening), or None for
    noise isotropic in normalized coordinates; initial_span_s: no marginalization before the window spans
    this long (FixedLagOptions.initial_span_s; for starts in motion); smoother: "fixed-lag" (the window)
    or "full" (incremental smoothing over the whole run, docs/incremental_smoothing.md)."""

    def __init__(self, imu_params, T_BC, pixel_sigma: float = 1.0, focal: float = 458.0, window: int = 10,
                 model: str = "structureless", loss: str = "cauchy", loss_threshold: float = 3.0,
                 keyframe_every: int = 1, marginalize_landmarks: bool = True, max_iterations: int = 8,
                 min_parallax_deg: float = 1.0, camera=None, initial_span_s: float = 0.0, smoother: str = "fixed-lag"):
        if keyframe_every < 1:
            raise ValueError("keyframe_every must be >= 1")
        if smoother not in ("fixed-lag", "full"):
            raise ValueError(f"smoother must be 'fixed-lag' or 'full', got {smoother!r}")
        self.params = imu_params
        self.vision = vision_options(T_BC, pixel_sigma / focal, model, loss, loss_threshold, min_parallax_deg)
        self.options = (incremental_options(report_keyframes=window) if smoother == "full"
                        else smoother_options(window, max_iterations, marginalize_landmarks))
        self.initial_span_s = float(initial_span_s)
        self.keyframe_every = int(keyframe_every)
        self.camera, self.focal = camera, float(focal)

    def run(self, imu_t_ns, imu_acc, imu_gyro, tracks, x0: KeyframeState, P0: np.ndarray,
            progress: bool = False, on_estimate: Callable[[OnlineEstimate], None] | None = None) -> VioResult:
        """Runs the smoother from the first frame (state x0, prior covariance P0 15x15) over
        every keyframe of `tracks` (previo.datasets.Tracks or [(t_ns, ids, uv)]) inside the IMU span.
        on_estimate(OnlineEstimate): each frame's online estimate as soon as it is made, keyframes (the
        smoother's latest, with its marginal covariance) and the frames between them (refined against the
        window's points, KeyframeLoop.frame)."""
        imu = ImuStream(imu_t_ns, imu_acc, imu_gyro)
        every = [f for f in frames_of(tracks) if imu.t[0] <= f[0] <= imu.t[-1]]
        frames = every[:: self.keyframe_every]
        if not frames:
            raise ValueError("Vio.run: no frame inside the IMU time span")
        loop = KeyframeLoop(imu, self.params, self.vision, self.options, self.camera, self.focal,
                            on_estimate=on_estimate, keyframe_covariance=True)
        t0, ids0, uv0 = frames[0]
        loop.start(t0, x0, P0, ids0, uv0, self.initial_span_s)
        it = frames[1:]
        if progress:
            from tqdm import tqdm

            it = tqdm(it, desc="vio", unit="kf")
        between = iter(every[1:])
        for t, ids, uv in it:
            if on_estimate is not None:  # the frames before this keyframe, against the current window
                for tf, idf, uvf in between:
                    if tf >= t:
                        break
                    loop.frame(tf, idf, uvf)
            loop.add_keyframe(t, ids, uv)
        cov, resets = loop.covariance(), loop.num_resets()
        smoothed, causal = loop.close()
        return VioResult(np.array([f[0] for f in frames], dtype=np.int64), smoothed, causal,
                         np.array([0.0, *loop.update_time_s]), loop.reports, resets, cov)


def batch_problem(imu_params, T_BC, imu_t_ns, imu_acc, imu_gyro, tracks, initial: list, P0: np.ndarray,
                  pixel_sigma: float = 1.0, focal: float = 458.0, model: str = "structureless", loss: str = "cauchy",
                  loss_threshold: float = 3.0, keyframe_every: int = 1, camera=None) -> tuple[Problem, np.ndarray]:
    """The whole-sequence problem: one keyframe per (k-th) frame with initial values `initial`
    (KeyframeState per keyframe), IMU and bias factors between consecutive keyframes (preintegrated at
    the initial biases), a prior (covariance P0) on the first, and every observation. Returns the
    problem and the keyframe stamps; solve it with previo._core.solve. camera: as for Vio."""
    imu = ImuStream(imu_t_ns, imu_acc, imu_gyro)
    frames = [f for f in frames_of(tracks)[::keyframe_every] if imu.t[0] <= f[0] <= imu.t[-1]]
    if len(initial) != len(frames):
        raise ValueError(f"batch_problem: {len(initial)} initial states for {len(frames)} keyframes")
    p = Problem(vision_options(T_BC, pixel_sigma / focal, model, loss, loss_threshold))
    for x in initial:
        p.add_keyframe(x)
    p.add_factor(PriorFactor.from_covariance(0, initial[0], np.asarray(P0, float)))
    for k, (t, ids, uv) in enumerate(frames):
        if k > 0:
            x = initial[k - 1]
            pim = imu.preintegrate(imu_params, frames[k - 1][0], t, x.bias_acc, x.bias_gyro)
            p.add_factor(ImuFactor(k - 1, k, pim))
            p.add_factor(BiasRandomWalkFactor(k - 1, k, pim.delta_t, imu_params))
        p.add_observations(k, ids, uv, None if camera is None else pixel_whitening(camera, focal, uv))
    return p, np.array([f[0] for f in frames], dtype=np.int64)
