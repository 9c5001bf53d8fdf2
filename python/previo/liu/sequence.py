"""One simulated sequence for Liu's comparison: N image frames, K IMU samples per frame, the same features
and noise for every estimator. Built from previo.sim (euroc-like room flight, EuRoC IMU noise, cam0),
with the camera rate set to imu_rate / K so that frame j is IMU sample j K. With rgbd=True every feature
also carries a measured depth z_C (Liu's RGB-D (u, v, d) model, eqs. 3-6)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from previo import ImuParams
from previo._core import (
    CameraExtrinsics,
    KeyframeState,
    LossKind,
    VisionModel,
    VisionOptions,
)
from previo.datasets.tracks import Tracks
from previo.geometry.rotations import quat_to_rot
from previo.sim import scenario, simulate


@dataclass
class LiuSequence:
    """IMU samples (n, 3) held over dt (n,) from sample k to k + 1; truth (R, p, v, b_a, b_g) at every
    sample 0..n; frames: the sample index of each image frame; obs[j] = (ids (m,), xn (m, 2)) of frame j;
    depth: None, or depth[j] (m,) the measured depths z_C [m] of obs[j] (RGB-D, noise vision.depth_sigma)."""

    params: ImuParams
    acc: np.ndarray
    gyro: np.ndarray
    dt: np.ndarray
    R: np.ndarray
    p: np.ndarray
    v: np.ndarray
    bias_acc: np.ndarray
    bias_gyro: np.ndarray
    frames: np.ndarray
    obs: list
    vision: VisionOptions
    samples_per_frame: int
    depth: list | None = None

    @property
    def num_frames(self) -> int:
        return len(self.frames)

    def truth_state(self, k: int, with_bias: bool = True) -> KeyframeState:
        z = np.zeros(3)
        return KeyframeState(self.R[k], self.p[k], self.v[k], self.bias_acc[k] if with_bias else z,
                             self.bias_gyro[k] if with_bias else z)

    def head(self, num_frames: int) -> LiuSequence:
        """The first num_frames frames (>= 2) and the samples between them: the same data, shorter."""
        if not 2 <= num_frames <= self.num_frames:
            raise ValueError(f"head: num_frames must be in [2, {self.num_frames}], not {num_frames}")
        n = self.frames[num_frames - 1]
        return dataclasses.replace(self, acc=self.acc[:n], gyro=self.gyro[:n], dt=self.dt[:n], R=self.R[:n + 1],
                                   p=self.p[:n + 1], v=self.v[:n + 1], bias_acc=self.bias_acc[:n + 1],
                                   bias_gyro=self.bias_gyro[:n + 1], frames=self.frames[:num_frames],
                                   obs=self.obs[:num_frames],
                                   depth=None if self.depth is None else self.depth[:num_frames])

    def imu_between(self, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The samples from frame j to frame j + 1."""
        a, b = self.frames[j], self.frames[j + 1]
        return self.acc[a:b], self.gyro[a:b], self.dt[a:b]


def make_sequence(num_frames: int, samples_per_frame: int = 10, seed: int = 0, imu_noise: bool = True,
                  camera_noise: bool = True, imu_rate_hz: float = 200.0, rgbd: bool = False,
                  depth_sigma: float = 0.01) -> LiuSequence:
    """The euroc-like scenario of `seed` cut to num_frames frames at imu_rate_hz / samples_per_frame,
    without gross outliers (the comparison is between Gaussian MAP estimators). rgbd: add the depth z_C
    of every feature's true point at the true pose, with N(0, depth_sigma^2) noise [m] if camera_noise
    (drawn from its own generator, so the (u, v) data are the same as without rgbd)."""
    if rgbd and not depth_sigma > 0:
        raise ValueError(f"make_sequence: depth_sigma must be > 0, not {depth_sigma}")
    if num_frames < 2 or samples_per_frame < 1:
        raise ValueError("make_sequence: need num_frames >= 2 and samples_per_frame >= 1")
    cam_rate = imu_rate_hz / samples_per_frame
    s = scenario("euroc-like", seed=seed, duration=(num_frames - 1) / cam_rate)
    s = dataclasses.replace(s, imu_rate_hz=imu_rate_hz, camera_rate_hz=cam_rate,
                            vision=dataclasses.replace(s.vision, outlier_fraction=0.0))
    d = simulate(s, imu_noise=imu_noise, camera_noise=camera_noise)
    assert d.tracks is not None and d.ground_truth is not None  # a simulation has both
    n = (num_frames - 1) * samples_per_frame
    t = d.imu.t_ns
    if len(t) < n + 1:
        raise ValueError(f"make_sequence: the simulation has {len(t)} IMU samples, {n + 1} needed")
    frame_t = d.tracks.frame_t_ns[:num_frames]
    frames = np.searchsorted(t, frame_t)
    if not np.array_equal(t[frames], frame_t) or not np.array_equal(frames, samples_per_frame * np.arange(num_frames)):
        raise ValueError("make_sequence: camera stamps do not fall on every K-th IMU stamp")
    gt = d.ground_truth
    assert gt.v is not None and gt.b_a is not None and gt.b_g is not None  # a simulation's full ground truth
    tracks = d.tracks
    assert isinstance(tracks, Tracks)  # a simulation's tracks are whole
    obs = []
    for j in range(num_frames):
        sel = tracks.frame == j
        xn = tracks.xn[sel]
        ok = np.all(np.isfinite(xn), axis=1)
        obs.append((tracks.track_id[sel][ok].astype(np.int64), np.ascontiguousarray(xn[ok], dtype=float)))
    T_BC = s.vision.T_BC
    depth = _depths(d, obs, frames, T_BC, depth_sigma if camera_noise else 0.0, seed) if rgbd else None
    vo = VisionOptions()
    vo.camera = CameraExtrinsics(T_BC[:3, :3], T_BC[:3, 3])
    vo.sigma = s.vision.pixel_sigma / s.vision.camera.intrinsics[0]  # 1 px in normalized coordinates
    vo.loss = LossKind.NONE
    vo.model = VisionModel.LANDMARK
    vo.depth_sigma = depth_sigma
    return LiuSequence(params=s.imu_params, acc=np.ascontiguousarray(d.imu.acc[:n]),
                       gyro=np.ascontiguousarray(d.imu.gyro[:n]), dt=np.diff(t[:n + 1]) * 1e-9,
                       R=quat_to_rot(gt.q[:n + 1]), p=gt.p[:n + 1], v=gt.v[:n + 1], bias_acc=gt.b_a[:n + 1],
                       bias_gyro=gt.b_g[:n + 1], frames=frames, obs=obs, vision=vo,
                       samples_per_frame=samples_per_frame, depth=depth)


def _depths(d, obs: list, frames: np.ndarray, T_BC: np.ndarray, sigma: float, seed: int) -> list:
    """Depth z_C = [R_BC^T (R_WB^T (p_W - p_WB) - t_BC)]_z of each observed track's true point at frame j's
    true pose, plus N(0, sigma^2)."""
    point_of = dict(zip(d.landmarks.track_id.tolist(), d.landmarks.p_W))
    R_WB, p_WB = quat_to_rot(d.ground_truth.q[frames]), d.ground_truth.p[frames]
    rng = np.random.default_rng([seed, 6])
    out = []
    for j, (ids, _) in enumerate(obs):
        P_W = np.array([point_of[int(i)] for i in ids]).reshape(-1, 3)
        P_C = ((P_W - p_WB[j]) @ R_WB[j] - T_BC[:3, 3]) @ T_BC[:3, :3]
        out.append(np.ascontiguousarray(P_C[:, 2] + sigma * rng.standard_normal(len(ids))))
    return out
