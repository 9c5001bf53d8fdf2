"""Visual-inertial MAP over the initialization window (docs/martinelli.md section 9), as VINS-Mono and
ORB-SLAM3 refine their closed-form or inertial-only start: one keyframe per frame of the window, initial
states propagated with the IMU from the closed-form state, IMU and bias random-walk factors between them,
every observation of the window (landmark model, Cauchy loss), and a prior that fixes the gauge (position
and yaw of the first frame) while tilt, velocity and biases are only loosely bounded. The smoother then
starts from the refined first state with that same prior (`prior_covariance`) and the window's frames are
replayed through it, so their information enters once; the marginal covariances describe the refined
states (the first frame's would count the window twice if the smoother started from it and replayed).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from previo._core import (
    KeyframeState,
    SolveReport,
    SolverOptions,
    marginal_covariance,
    solve,
)
from previo.backend.keyframes import ImuStream, frames_of
from previo.backend.vio import batch_problem
from previo.init.in_motion import InitStatus
from previo.init.window import camera_transform


@dataclass
class WindowRefinement:
    """t_ns: stamps of the window's frames; initial: the closed-form state propagated with the IMU at
    those stamps; states: the refined KeyframeState per frame (world frame of the closed-form state:
    gravity-aligned, yaw and position of the first frame kept); covariance_first, covariance_last: 15x15
    marginal covariances [rot, pos, vel, b_a, b_g] of the first and last state (tangent on the right);
    prior_covariance: the refinement's prior on the first frame (gauge_prior, at the refined attitude);
    report: the solver's SolveReport."""

    t_ns: np.ndarray
    initial: list
    states: list
    covariance_first: np.ndarray
    covariance_last: np.ndarray
    prior_covariance: np.ndarray
    report: SolveReport


def gauge_prior(R: np.ndarray, sigma_tilt: float, sigma_yaw: float, sigma_pos: float, sigma_vel: float,
                sigma_acc_bias: float, sigma_gyro_bias: float) -> np.ndarray:
    """15x15 prior covariance [rot, pos, vel, b_a, b_g] at attitude R_WB: roll and pitch (about world x, y)
    sigma_tilt, yaw sigma_yaw, written for the body-frame (right) rotation perturbation: R^T diag R."""
    P = np.diag(np.r_[[0.0] * 3, [sigma_pos] * 3, [sigma_vel] * 3, [sigma_acc_bias] * 3, [sigma_gyro_bias] * 3] ** 2)
    P[:3, :3] = R.T @ np.diag([sigma_tilt**2, sigma_tilt**2, sigma_yaw**2]) @ R
    return P


def refine_window(imu, tracks, calibration, init, imu_params, sigma_tilt: float = 0.1, sigma_vel: float = 1.0,
                  sigma_acc_bias: float = 0.05, sigma_gyro_bias: float = 0.02, sigma_yaw: float = 1e-3,
                  sigma_pos: float = 1e-3, pixel_sigma: float = 1.0, max_iterations: int = 50) -> WindowRefinement:
    """imu: ImuData; tracks: previo.datasets.Tracks (or [(t_ns, ids, uv)]) holding the window's frames;
    calibration: previo.datasets.Calibration (T_BC and the camera's focal length for pixel_sigma);
    init: a unique previo.init.InMotionInit (its t_ns, frames_used, state and biases); imu_params: the
    preintegration noise. Sigmas: the prior on the first frame (radians, metres, m/s, m/s^2, rad/s);
    sigma_acc_bias and sigma_gyro_bias should be the sensor's turn-on bias spread, since 1 s of data hardly
    separates b_a from tilt (sigma_tilt ~ sigma_acc_bias / g in the result)."""
    if init.status != InitStatus.UNIQUE or init.state is None or init.bias_acc is None or init.bias_gyro is None:
        raise ValueError(f"refine_window: needs a unique in-motion initialization, got '{init.status}': {init.reason}")
    camera = getattr(calibration, "camera", None)
    if camera is None:
        raise ValueError("refine_window: the calibration has no camera (focal length for pixel_sigma)")
    R_BC, t_BC = camera_transform(calibration)
    T_BC = np.eye(4)
    T_BC[:3, :3], T_BC[:3, 3] = R_BC, t_BC
    frames = [f for f in frames_of(tracks) if f[0] >= init.t_ns][: init.frames_used]
    if len(frames) != init.frames_used or frames[0][0] != init.t_ns:
        raise ValueError(f"refine_window: tracks hold {len(frames)} of the window's {init.frames_used} frames "
                         f"from t = {init.t_ns} ns")
    stream = ImuStream(imu.t_ns, imu.acc, imu.gyro)
    R0 = np.asarray(init.state.R)
    xs = [KeyframeState(R0, np.asarray(init.state.p), np.asarray(init.state.v), np.asarray(init.bias_acc),
                        np.asarray(init.bias_gyro))]
    for (ta, _, _), (tb, _, _) in pairwise(frames):  # Forster eq. (33) at the closed-form biases
        x = xs[-1]
        R, p, v = stream.preintegrate(imu_params, ta, tb, x.bias_acc, x.bias_gyro).predict(
            x.R, x.p, x.v, x.bias_acc, x.bias_gyro)
        xs.append(KeyframeState(R, p, v, x.bias_acc, x.bias_gyro))
    P0 = gauge_prior(R0, sigma_tilt, sigma_yaw, sigma_pos, sigma_vel, sigma_acc_bias, sigma_gyro_bias)
    problem, stamps = batch_problem(imu_params, T_BC, imu.t_ns, imu.acc, imu.gyro, frames, xs, P0,
                                    pixel_sigma=pixel_sigma, focal=float(camera.intrinsics[0]), model="landmark",
                                    camera=camera)
    options = SolverOptions()
    options.max_iterations = int(max_iterations)
    report = solve(problem, options)
    n = problem.num_keyframes
    C = marginal_covariance(problem, [0, n - 1], options)
    states = list(problem.states)
    prior = gauge_prior(np.asarray(states[0].R), sigma_tilt, sigma_yaw, sigma_pos, sigma_vel, sigma_acc_bias,
                        sigma_gyro_bias)
    return WindowRefinement(stamps, xs, states, C[:15, :15], C[15:, 15:], prior, report)
