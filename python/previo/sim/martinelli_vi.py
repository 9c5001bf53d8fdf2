"""Martinelli's section VI.1 motion generator (IROS 2013): from the initial true state r = (0.5, 0.5, 0.5) m,
v = (0.1, 0.1, 0.1) m/s, q = 1 (roll = pitch = yaw = 0), the world linear acceleration and the body angular
rate are drawn at 100 Hz as independent zero-mean Gaussians with covariances (1 m/s^2)^2 I and (10 deg/s)^2 I
and held over each 0.01 s step. The sensors of section VI.2 (IMU noise, bias random walks, bearings at
10 Hz with 1 deg noise, the slightly wrong camera-IMU calibration) are the `martinelli-vi` scenario of
previo.sim.scenarios, which calls `martinelli_vi_trajectory`.
"""

from __future__ import annotations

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
    K = int(round(duration / DT))
    rng = np.random.default_rng([int(seed), 2013])
    draws = rng.standard_normal((K, 2, 3))  # step-major: step k gets the same numbers for every K
    a = ACC_SIGMA * draws[:, 0]
    omega = RATE_SIGMA * draws[:, 1]
    return PiecewiseTrajectory.from_inputs(DT * np.arange(K + 1), R0, P0, V0, a, omega)
