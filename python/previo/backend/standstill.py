"""Standstill: the one home of telling the IMU at rest, and the standstill initializer (gravity direction,
gyro bias and v = 0 from a still interval at the start of a sequence; EuRoC's recordings start with the
MAV standing still).

At rest the accelerometer measures the specific force f_B = R_WB^T (0, 0, g) + b_a and the gyroscope
measures b_g (the Earth rate is below the noise of MEMS gyros). Still means: the means of consecutive
windows stay within gyro_dev_max / acc_dev_max of the first window's. Window means, not per-sample
spreads, because a standing MAV vibrates (EuRoC V1_01: accelerometer std ~0.3 m/s^2 while still). The
mean gyro is the gyro bias; the mean accelerometer direction gives roll and pitch (yaw is unobservable,
a gauge freedom of VIO, and set to zero: gravity_aligned_rotation); the part of b_a along gravity is
|f| - g, the tilt absorbs the rest (it is not separable from the attitude at rest).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from previo._core import KeyframeState
from previo.datasets.imu import ImuData
from previo.geometry.gravity import gravity_aligned_rotation

WINDOW_S = 0.5        # still-test window [s]
GYRO_DEV_MAX = 0.01   # largest deviation of a window's mean rate from the first window's [rad/s]
ACC_DEV_MAX = 0.15    # the same for the specific force [m/s^2]


@dataclass
class StandstillResult:
    state: KeyframeState     # R_WB (yaw 0), p given, v = 0, b_a along gravity, b_g = mean gyro
    covariance: np.ndarray   # 15x15 prior covariance in the keyframe tangent order
    t_end_ns: int            # end of the still interval used
    samples: int


def _still_until(acc: np.ndarray, gyro: np.ndarray, step: int, gyro_dev_max: float, acc_dev_max: float) -> int:
    """Index of the last sample of the consecutive windows of `step` samples from the first whose means stay
    within the thresholds of the first window's; 0 when the second window already differs."""
    a0, g0 = acc[:step].mean(axis=0), gyro[:step].mean(axis=0)
    end = 0
    for k in range(step, acc.shape[0] - step + 1, step):
        da = np.linalg.norm(acc[k:k + step].mean(axis=0) - a0)
        dg = np.linalg.norm(gyro[k:k + step].mean(axis=0) - g0)
        if da > acc_dev_max or dg > gyro_dev_max:
            break
        end = k + step - 1
    return end


def detect_standstill(t_ns: np.ndarray, acc: np.ndarray, gyro: np.ndarray, window_s: float = WINDOW_S,
                      gyro_dev_max: float = GYRO_DEV_MAX, acc_dev_max: float = ACC_DEV_MAX) -> int:
    """End stamp (ns) of the still interval at the start (windows of `window_s`, module docstring). Raises
    ValueError if the first two windows already differ."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    acc, gyro = np.asarray(acc, float).reshape(-1, 3), np.asarray(gyro, float).reshape(-1, 3)
    if t_ns.size < 4:
        raise ValueError("detect_standstill: need at least 4 IMU samples")
    step = max(2, round(window_s / (float(np.median(np.diff(t_ns))) * 1e-9)))
    end = _still_until(acc, gyro, step, gyro_dev_max, acc_dev_max)
    if end == 0:
        raise ValueError(f"detect_standstill: the IMU moves within the first {2 * window_s} s (no still start)")
    return int(t_ns[end])


def is_standstill(imu: ImuData, t0_ns: int, t1_ns: int, gravity: float = 9.81, window_s: float = WINDOW_S,
                  gyro_dev_max: float = GYRO_DEV_MAX, acc_dev_max: float = ACC_DEV_MAX) -> bool:
    """Whether the IMU is still over all of [t0, t1] by the same test as detect_standstill, with windows
    of at most half the interval (so that a short interval still has two), and |mean acc| within
    3 acc_dev_max of g."""
    m = (imu.t_ns >= t0_ns) & (imu.t_ns <= t1_ns)
    n = int(m.sum())
    if n < 4:
        return False
    acc, gyro = imu.acc[m], imu.gyro[m]
    dt = float(np.median(np.diff(imu.t_ns[m]))) * 1e-9
    step = max(2, min(round(window_s / dt), n // 2))
    end = _still_until(acc, gyro, step, gyro_dev_max, acc_dev_max)
    return bool(end >= n - step and abs(np.linalg.norm(acc.mean(axis=0)) - gravity) <= 3 * acc_dev_max)


def standstill_init(t_ns: np.ndarray, acc: np.ndarray, gyro: np.ndarray, t_end_ns: int | None = None,
                    gravity: float = 9.81, position=(0.0, 0.0, 0.0), sigma_yaw: float = 1e-3,
                    sigma_pos: float = 1e-3, sigma_vel: float = 0.01, sigma_acc_bias: float = 0.1,
                    sigma_tilt: float | None = None) -> StandstillResult:
    """State and prior covariance at the end of the still interval [t_ns[0], t_end_ns] (detected with
    detect_standstill when None). The gyro-bias sigma is the standard error of the mean; the tilt sigma
    (default) is the accelerometer-bias sigma over g, the attitude error an unknown b_a causes."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    acc, gyro = np.asarray(acc, float).reshape(-1, 3), np.asarray(gyro, float).reshape(-1, 3)
    if t_end_ns is None:
        t_end_ns = detect_standstill(t_ns, acc, gyro)
    sel = t_ns <= t_end_ns
    n = int(sel.sum())
    if n < 10:
        raise ValueError(f"standstill_init: only {n} IMU samples in the still interval (need >= 10)")
    f = acc[sel].mean(axis=0)
    bg = gyro[sel].mean(axis=0)
    fn = np.linalg.norm(f)
    if not 0.5 * gravity < fn < 1.5 * gravity:
        raise ValueError(f"standstill_init: mean specific force {fn:.3f} m/s^2 is not near g = {gravity}")
    R = gravity_aligned_rotation(-f)
    ba = (fn - gravity) * f / fn
    state = KeyframeState(R, np.asarray(position, float), np.zeros(3), ba, bg)
    sigma_bg = gyro[sel].std(axis=0).max() / np.sqrt(n / 20.0) + 1e-6  # vibration is correlated over ~20 samples
    tilt = sigma_acc_bias / gravity if sigma_tilt is None else sigma_tilt
    # Rotation error is on the right (body frame); the world yaw direction in body coordinates is R^T e_z.
    up_B = R.T @ np.array([0.0, 0.0, 1.0])
    C_rot = tilt**2 * (np.eye(3) - np.outer(up_B, up_B)) + sigma_yaw**2 * np.outer(up_B, up_B)
    C = np.zeros((15, 15))
    C[0:3, 0:3] = C_rot
    C[3:6, 3:6] = sigma_pos**2 * np.eye(3)
    C[6:9, 6:9] = sigma_vel**2 * np.eye(3)
    C[9:12, 9:12] = sigma_acc_bias**2 * np.eye(3)
    C[12:15, 12:15] = sigma_bg**2 * np.eye(3)
    return StandstillResult(state, C, int(t_ns[sel][-1]), n)


def interval_at_rest(acc: np.ndarray, gyro: np.ndarray, R_WB: np.ndarray, bias_acc, bias_gyro, gravity: float,
                     acc_dev_max: float = ACC_DEV_MAX, gyro_dev_max: float = GYRO_DEV_MAX) -> bool:
    """Whether the IMU samples of an interval look at rest for the estimated attitude and biases: the
    mean specific force within acc_dev_max [m/s^2] of R_WB^T (0, 0, g) + b_a and the mean rate within
    gyro_dev_max [rad/s] of b_g (means, as detect_standstill, because a standing MAV vibrates). A constant
    velocity passes this test too: the caller adds a test on the images (median_disparity)."""
    acc, gyro = np.asarray(acc, float).reshape(-1, 3), np.asarray(gyro, float).reshape(-1, 3)
    if acc.shape[0] == 0:
        return False
    f_rest = np.asarray(R_WB, float).T @ np.array([0.0, 0.0, gravity]) + np.asarray(bias_acc, float)
    return bool(np.linalg.norm(acc.mean(axis=0) - f_rest) <= acc_dev_max
                and np.linalg.norm(gyro.mean(axis=0) - np.asarray(bias_gyro, float)) <= gyro_dev_max)


def median_disparity(ids_a: np.ndarray, xn_a: np.ndarray, ids_b: np.ndarray, xn_b: np.ndarray) -> tuple[float, int]:
    """Median image motion (normalized coordinates) of the landmarks seen in both frames, and their number
    (nan, 0 when none is shared)."""
    _, ia, ib = np.intersect1d(np.asarray(ids_a), np.asarray(ids_b), assume_unique=True, return_indices=True)
    if ia.size == 0:
        return float("nan"), 0
    d = np.linalg.norm(np.asarray(xn_a)[ia] - np.asarray(xn_b)[ib], axis=1)
    return float(np.median(d)), int(ia.size)
