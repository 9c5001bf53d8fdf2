"""Martinelli's section VI.1 motion generator (IROS 2013): from the initial true state r = (0.5, 0.5, 0.5) m,
v = (0.1, 0.1, 0.1) m/s, q = 1 (roll = pitch = yaw = 0), the world linear acceleration and the body angular
rate are drawn at 100 Hz as independent zero-mean Gaussians with covariances (1 m/s^2)^2 I and (10 deg/s)^2 I
and held over each 0.01 s step. The sensors of section VI.2 (IMU noise, bias random walks, bearings at
10 Hz with 1 deg noise, the slightly wrong camera-IMU calibration) are the `martinelli-vi` scenario of
previo.sim.scenarios, which calls `martinelli_vi_trajectory`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from previo.sim.trajectory import PiecewiseTrajectory

DT = 0.01                              # 100 Hz
DEFAULT_DURATION = 10.0                # [s]; the paper does not state the length of its runs
R0 = np.eye(3)
P0 = np.array([0.5, 0.5, 0.5])         # [m]
V0 = np.array([0.1, 0.1, 0.1])         # [m/s]
ACC_SIGMA = 1.0                        # [m/s^2]
RATE_SIGMA = np.deg2rad(10.0)          # [rad/s]


def martinelli_vi_trajectory(seed: int, duration: float | None = None) -> PiecewiseTrajectory:
    """The random section VI.1 trajectory of a seed on knots 0, 0.01, ..., duration [s] (default 10 s).
    The draws of step k do not depend on the duration, so a shorter run is a prefix of a longer one."""
    duration = DEFAULT_DURATION if duration is None else float(duration)
    if not duration >= DT:
        raise ValueError(f"martinelli-vi: duration must be >= {DT} s, got {duration}")
    K = round(duration / DT)
    rng = np.random.default_rng([int(seed), 2013])
    draws = rng.standard_normal((K, 2, 3))  # step-major: step k gets the same numbers for every K
    a = ACC_SIGMA * draws[:, 0]
    omega = RATE_SIGMA * draws[:, 1]
    return PiecewiseTrajectory.from_inputs(DT * np.arange(K + 1), R0, P0, V0, a, omega)


@dataclass
class MartinelliRun:
    """One simulated section VI run: imu (ImuData, 100 Hz), frame_t_ns (F,), bearings (F, 2, 3) in the true
    camera frame ordered as the features f^1 = 0, f^2 = (2, 0, 1); truth at the IMU stamps: t_ns, p, v (N, 3),
    R (N, 3, 3), bias_acc, bias_gyro (N, 3); features (2, 3); params: the ImuParams of the scenario;
    T_BC: the true camera pose in the body frame (the filter assumes the identity); bearing_sigma [rad]."""

    imu: object
    frame_t_ns: np.ndarray
    bearings: np.ndarray
    t_ns: np.ndarray
    p: np.ndarray
    v: np.ndarray
    R: np.ndarray
    bias_acc: np.ndarray
    bias_gyro: np.ndarray
    features: np.ndarray
    params: object
    T_BC: np.ndarray
    bearing_sigma: float


def martinelli_vi_run(seed: int, duration: float | None = None, imu_noise: bool = True,
                      camera_noise: bool = True) -> MartinelliRun:
    """Simulates the `martinelli-vi` scenario (previo.sim.scenarios) and orders its bearings by feature."""
    from previo.geometry.rotations import quat_to_rot
    from previo.sim.scenarios import scenario
    from previo.sim.simulate import simulate

    s = scenario("martinelli-vi", seed, duration)
    d = simulate(s, imu_noise=imu_noise, camera_noise=camera_noise)
    lm, tr, gt = d.landmarks, d.tracks, d.ground_truth
    assert lm is not None and tr is not None and gt is not None  # a simulation has all three
    assert gt.v is not None and gt.b_a is not None and gt.b_g is not None  # and its full ground truth
    if s.vision.bearing_sigma is None:
        raise ValueError("martinelli_vi_run: the scenario's vision is not bearings-only (bearing_sigma is None)")
    # track id -> feature index (the scenario's landmark order)
    feat_of = {int(t): int(np.argmin(np.linalg.norm(s.landmarks - p, axis=1))) for t, p in zip(lm.track_id, lm.p_W)}
    b = np.full((tr.num_frames, len(s.landmarks), 3), np.nan)
    for j, obs in enumerate(tr):
        for tid, bearing in zip(obs.ids, obs.bearings):
            b[j, feat_of[int(tid)]] = bearing
    return MartinelliRun(d.imu, np.asarray(tr.frame_t_ns), b, gt.t_ns, gt.p, gt.v, quat_to_rot(gt.q), gt.b_a, gt.b_g,
                         np.asarray(s.landmarks, float), s.imu_params, np.asarray(s.vision.T_BC), s.vision.bearing_sigma)
