"""Shared plumbing of the back-end's Python front door: IMU between keyframes, frames of tracks, options."""

from __future__ import annotations

import numpy as np

from previo._core import (
    CameraExtrinsics,
    KeyframeState,
    LossKind,
    VisionModel,
    VisionOptions,
)
from previo.imu import PreintegratedImu, held_samples, preintegrate_interval

_LOSSES = {"none": LossKind.NONE, "huber": LossKind.HUBER, "cauchy": LossKind.CAUCHY}
_MODELS = {"structureless": VisionModel.STRUCTURELESS, "landmark": VisionModel.LANDMARK}


def vision_options(T_BC: np.ndarray, sigma: float, model: str = "structureless", loss: str = "cauchy",
                   loss_threshold: float = 3.0, min_parallax_deg: float = 1.0) -> VisionOptions:
    """VisionOptions from a 4x4 T_BC (camera pose in the body frame), the std of a normalized image
    coordinate (pixel sigma / focal length), the landmark model and the robust loss."""
    T = np.asarray(T_BC, float)
    if T.shape != (4, 4):
        raise ValueError(f"T_BC must be 4x4, got {T.shape}")
    if model not in _MODELS:
        raise ValueError(f"model must be one of {sorted(_MODELS)}, got '{model}'")
    if loss not in _LOSSES:
        raise ValueError(f"loss must be one of {sorted(_LOSSES)}, got '{loss}'")
    o = VisionOptions()
    o.camera = CameraExtrinsics(T[:3, :3], T[:3, 3])
    o.sigma = float(sigma)
    o.model = _MODELS[model]
    o.loss = _LOSSES[loss]
    o.loss_threshold = float(loss_threshold)
    o.min_parallax_deg = float(min_parallax_deg)
    return o


def pixel_whitening(camera, focal: float, uv: np.ndarray) -> np.ndarray:
    """(N, 2, 2) per-observation whitening W for image noise that is isotropic in the pixels of the
    distorted image (docs/backend.md, "Vision"): W = diag(fx, fy) / focal J_d(uv), J_d = d distorted / d
    undistorted at the undistorted normalized uv (N, 2), so that W r / (pixel_sigma / focal) is the
    residual in pixel sigmas to first order. camera: previo.datasets.CameraModel."""
    fx, fy = camera.intrinsics[:2]
    J = camera.distort_jacobian(np.asarray(uv, float).reshape(-1, 2))
    return np.ascontiguousarray(np.array([[fx], [fy]]) / focal * J)


def frames_of(tracks) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """[(t_ns, landmark ids int64 (N,), normalized uv (N, 2))] from a previo.datasets.Tracks (its `xn`,
    outliers included: the back-end is robust to them) or from such a list."""
    if hasattr(tracks, "frame_t_ns"):
        return [(int(f.t_ns), np.ascontiguousarray(f.ids, dtype=np.int64), np.ascontiguousarray(f.xn, dtype=float))
                for f in tracks]
    return [(int(t), np.ascontiguousarray(i, dtype=np.int64), np.ascontiguousarray(uv, dtype=float).reshape(-1, 2))
            for t, i, uv in tracks]


class ImuStream:
    """IMU samples (zero-order hold, docs/conventions.md) preintegrated over arbitrary [t_a, t_b)."""

    def __init__(self, t_ns: np.ndarray, acc: np.ndarray, gyro: np.ndarray):
        self.t = np.asarray(t_ns, dtype=np.int64)
        self.acc = np.ascontiguousarray(acc, dtype=float).reshape(-1, 3)
        self.gyro = np.ascontiguousarray(gyro, dtype=float).reshape(-1, 3)
        if self.t.size < 2 or self.acc.shape[0] != self.t.size or self.gyro.shape[0] != self.t.size:
            raise ValueError("ImuStream: t_ns (N >= 2,), acc (N, 3), gyro (N, 3) must agree")
        if np.any(np.diff(self.t) <= 0):
            k = int(np.argmax(np.diff(self.t) <= 0))
            raise ValueError(f"ImuStream: IMU stamps not strictly increasing at sample {k + 1}")

    def samples(self, t_a: int, t_b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(acc, gyro, dt) of the held samples covering [t_a, t_b] ns (previo.imu.held_samples)."""
        return held_samples(self.t, self.acc, self.gyro, t_a, t_b)

    def preintegrate(self, params, t_a: int, t_b: int, bias_acc, bias_gyro) -> PreintegratedImu:
        """The samples over [t_a, t_b] (previo.imu.preintegrate_interval) at the given bias."""
        return preintegrate_interval(params, self.t, self.acc, self.gyro, t_a, t_b, bias_acc, bias_gyro)

    def propagate(self, params, x: KeyframeState, t_a: int, t_b: int) -> KeyframeState:
        """x (the state at t_a) predicted to t_b with the samples over [t_a, t_b] at its bias
        (PreintegratedImu.predict, Forster eq. 44); the bias is kept."""
        pim = self.preintegrate(params, t_a, t_b, x.bias_acc, x.bias_gyro)
        R, p, v = pim.predict(x.R, x.p, x.v, x.bias_acc, x.bias_gyro)
        return KeyframeState(R, p, v, x.bias_acc, x.bias_gyro)
