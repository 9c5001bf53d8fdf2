"""IMU synthesis, exact for the zero-order-hold model of Forster eq. (24) (docs/sim.md).

On a `PiecewiseTrajectory` the body rate omega_k and world acceleration a_k are constant on [t_k, t_k+1),
so the held sample that reproduces the next state exactly is

    gyro_k = omega_k + b_g,k + eta_g,k,   acc_k = R_k^T (a_k - g_W) + b_a,k + eta_a,k,

with g_W = (0, 0, -g). Noise as ImuParams defines it (conventions.md): white eta ~ N(0, sigma^2 / dt_k),
bias random walk b_k+1 = b_k + N(0, sigma_b^2 dt_k). The bias held over [t_k, t_k+1) is b_k.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from previo import ImuParams
from previo.datasets.imu import ImuData
from previo.sim.trajectory import PiecewiseTrajectory


@dataclass
class ImuSimulation:
    """The samples (at the knots t_0..t_K-1) and the true biases b_g, b_a held over each interval (K, 3)."""

    imu: ImuData
    bias_gyro: np.ndarray
    bias_acc: np.ndarray


def synthesize_imu(traj: PiecewiseTrajectory, t_ns: np.ndarray, params: ImuParams | None = None,
                   rng: np.random.Generator | None = None, bias_acc0=None, bias_gyro0=None,
                   gravity: float | None = None, noise: bool = True) -> ImuSimulation:
    """Samples at t_ns[0..K-1] for a piecewise trajectory whose knots are t_ns (K+1 stamps, relative
    seconds (t_ns - t_ns[0]) * 1e-9). params: noise densities and gravity (None: no noise, g = 9.81 or
    `gravity`). Biases start at bias_acc0 / bias_gyro0 (default zero) and walk when noise is on."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    K = t_ns.shape[0] - 1
    if traj.a.shape[0] != K:
        raise ValueError(f"trajectory has {traj.a.shape[0]} segments, stamps give {K}")
    dt = np.diff(t_ns) * 1e-9
    g = gravity if gravity is not None else (params.gravity if params is not None else 9.81)
    f_W = traj.a + np.array([0.0, 0.0, g])  # a - g_W
    acc = np.einsum("kji,kj->ki", traj.R[:-1], f_W)  # R_k^T f_W
    gyro = traj.omega.copy()
    bg = np.broadcast_to(np.zeros(3) if bias_gyro0 is None else np.asarray(bias_gyro0, float), (K, 3)).copy()
    ba = np.broadcast_to(np.zeros(3) if bias_acc0 is None else np.asarray(bias_acc0, float), (K, 3)).copy()
    if noise and params is not None:
        rng = np.random.default_rng() if rng is None else rng
        sq = np.sqrt(dt)[:, None]
        # bias random walks: b_k = b_0 + sum_{j<k} sigma_b sqrt(dt_j) xi_j
        steps_g = params.gyro_random_walk * sq[:-1] * rng.standard_normal((K - 1, 3))
        steps_a = params.accel_random_walk * sq[:-1] * rng.standard_normal((K - 1, 3))
        bg[1:] += np.cumsum(steps_g, axis=0)
        ba[1:] += np.cumsum(steps_a, axis=0)
        gyro += params.gyro_noise_density / sq * rng.standard_normal((K, 3))
        acc += params.accel_noise_density / sq * rng.standard_normal((K, 3))
    gyro += bg
    acc += ba
    return ImuSimulation(ImuData(t_ns[:-1], gyro, acc), bg, ba)
