"""The three estimators of Liu's comparison on one LiuSequence, all solved by the same back-end
(previo._core Problem + Levenberg-Marquardt, landmarks as variables eliminated by the Schur complement):

- "naive": a state at every IMU sample, the per-sample residuals of Liu eqs. (31)-(33) (NaiveImuFactor)
  and a bias random walk per sample; vision on the frame states;
- "euler": a state per frame, Euler-angle preintegration (Lupton & Sukkarieh, Liu Algorithms 1-3,
  EulerImuFactor) and a bias random walk per frame interval;
- "manifold": the same with Forster's on-manifold preintegration (ImuFactor).

Every estimator gets the same prior on the first pose (at the truth: the gauge) and the same initial values: dead reckoning of all samples from the first true pose and
velocity with zero biases ("one-off" initialization, Liu section 4.2), or `solve_incremental`.
On an RGB-D sequence (make_sequence(..., rgbd=True)) every estimator uses the (u, v, d) features (Liu's
setting): the depth row is part of each landmark's rows in the back-end's Schur elimination.
"""

from __future__ import annotations

import resource
import time
from dataclasses import dataclass, field

import numpy as np

from previo._core import (
    BiasRandomWalkFactor,
    EulerImuFactor,
    EulerPreintegratedImu,
    ImuFactor,
    KeyframeState,
    PreintegratedImu,
    PriorFactor,
    Problem,
    SolverOptions,
    add_naive_imu_chain,
    so3_exp,
    so3_log,
    solve,
)
from previo.liu.sequence import LiuSequence

METHODS = ("naive", "euler", "manifold")

# Prior on the first pose only: it fixes the gauge (yaw and position are unobservable). Velocity and
# biases are left to the data, as in Liu's state vector, so that no prior pulls the estimate.
PRIOR_SIGMA_ROT = 1e-6
PRIOR_SIGMA_POS = 1e-6
# Bias prior (sigma_acc [m/s^2], sigma_gyro [rad/s]) for incremental solves, where the first frames leave
# the biases unobservable; the simulated biases are drawn with sigmas 0.05 and 0.02 (previo.sim).
BIAS_PRIOR = (0.1, 0.05)


@dataclass
class Estimate:
    """Result of one estimator: states at the image frames, timings [s], the solver report(s), the size of
    the problem and the process's peak resident memory after the solve [MB]."""

    method: str
    states: list
    total_time_s: float
    solve_time_s: float
    reports: list
    num_states: int
    peak_rss_mb: float
    errors: dict = field(default_factory=dict)


def solver_options(dense: bool = False) -> SolverOptions:
    """Levenberg-Marquardt to a tight minimum (relative cost decrease 1e-12, step 1e-10, up to 200
    iterations): over short sequences the cost has flat valleys (velocity, scale, biases) where the default
    tolerance stops early at different points for different problems, and the comparison is between the
    MAP estimates. Marquardt's damping D = diag(H): the three formulations parametrize the same motion
    differently (Euler angles, the manifold, 91 full-rate states), and diag(H) scaling makes the damped
    steps invariant to that. dense=True factors the reduced system densely at any size (as a dense solver
    would: the cost model behind the paper's naive timing)."""
    o = SolverOptions()
    o.max_iterations = 200
    o.relative_cost_tol = 1e-12
    o.step_tol = 1e-10
    o.diagonal_damping = True
    if dense:
        o.dense_max_dim = 1 << 30
    return o


def dead_reckoning(seq: LiuSequence, start: KeyframeState, first: int = 0, last: int | None = None) -> list:
    """States at samples first..last propagated from `start` (at sample first) with its biases by the
    zero-order-hold model (Forster eq. 24)."""
    last = len(seq.dt) if last is None else last
    g = seq.params.gravity_vector
    R, p, v = start.R.copy(), start.p.copy(), start.v.copy()
    ba, bg = start.bias_acc, start.bias_gyro
    out = [KeyframeState(R, p, v, ba, bg)]
    for k in range(first, last):
        dt = seq.dt[k]
        a_W = R @ (seq.acc[k] - ba) + g
        p = p + v * dt + 0.5 * a_W * dt * dt
        v = v + a_W * dt
        R = R @ so3_exp((seq.gyro[k] - bg) * dt)
        out.append(KeyframeState(R, p, v, ba, bg))
    return out


INIT_BIASES = ("zero", "truth")


def initial_start(seq: LiuSequence, init_biases: str = "zero") -> KeyframeState:
    """First true pose and velocity; biases zero or at the truth (a calibrated IMU)."""
    if init_biases not in INIT_BIASES:
        raise ValueError(f"init_biases must be one of {INIT_BIASES}, not '{init_biases}'")
    return seq.truth_state(0, with_bias=init_biases == "truth")


def _add_priors(problem: Problem, start: KeyframeState, bias_prior) -> None:
    problem.add_factor(PriorFactor.pose(0, start, PRIOR_SIGMA_ROT, PRIOR_SIGMA_POS))
    if bias_prior is not None:
        problem.add_factor(PriorFactor.bias(0, start, float(bias_prior[0]), float(bias_prior[1])))


def _add_frame_observations(problem: Problem, seq: LiuSequence, frame: int, key: int) -> None:
    """Frame `frame`'s features on keyframe `key`: (u, v), or (u, v, d) if the sequence is RGB-D."""
    ids, xn = seq.obs[frame]
    if seq.depth is None:
        problem.add_observations(key, ids, xn)
    else:
        problem.add_rgbd_observations(key, ids, xn, seq.depth[frame])


def _preintegrated_factor(method: str, seq: LiuSequence, j: int, bias_acc, bias_gyro):
    """The preintegrated IMU factor from frame j to frame j + 1 (keys j, j + 1)."""
    acc, gyro, dt = seq.imu_between(j)
    if method == "manifold":
        pim = PreintegratedImu(seq.params, bias_acc, bias_gyro)
        pim.integrate_batch(acc, gyro, dt)
        return ImuFactor(j, j + 1, pim)
    euler = EulerPreintegratedImu(seq.params, bias_acc, bias_gyro)
    euler.integrate_batch(acc, gyro, dt)
    return EulerImuFactor(j, j + 1, euler)


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def solve_one_off(seq: LiuSequence, method: str, options: SolverOptions | None = None,
                  init_biases: str = "zero", bias_prior=None) -> Estimate:
    """All states initialized at once by dead reckoning from initial_start(seq, init_biases), then one
    solve (Liu Fig. 5a). The preintegrations are linearized at the initial biases. bias_prior: None, or
    (sigma_acc, sigma_gyro) of a prior on the first state's biases at their initial values."""
    if method not in METHODS:
        raise ValueError(f"unknown method '{method}' (known: {', '.join(METHODS)})")
    options = options or solver_options()
    start = initial_start(seq, init_biases)
    init = dead_reckoning(seq, start)
    t0 = time.perf_counter()
    problem = Problem(seq.vision)
    if method == "naive":
        for x in init:
            problem.add_keyframe(x)
        add_naive_imu_chain(problem, 0, seq.acc, seq.gyro, seq.dt, seq.params)
        keys = list(seq.frames)
    else:
        for f in seq.frames:
            problem.add_keyframe(init[f])
        for j in range(seq.num_frames - 1):
            problem.add_factor(_preintegrated_factor(method, seq, j, start.bias_acc, start.bias_gyro))
            problem.add_factor(BiasRandomWalkFactor(j, j + 1, float(np.sum(seq.imu_between(j)[2])), seq.params))
        keys = list(range(seq.num_frames))
    _add_priors(problem, start, bias_prior)
    for j, key in enumerate(keys):
        _add_frame_observations(problem, seq, j, int(key))
    report = solve(problem, options)
    total = time.perf_counter() - t0
    states = [problem.state(int(k)) for k in keys]
    est = Estimate(method, states, total, report.time_s, [report], problem.num_keyframes, _peak_rss_mb())
    est.errors = frame_errors(seq, states)
    return est


def solve_incremental(seq: LiuSequence, method: str = "manifold", options: SolverOptions | None = None,
                      on_frame=None, init_biases: str = "zero", bias_prior=None) -> Estimate:
    """Frames introduced one at a time (Liu Fig. 5b): frame j + 1 is initialized by the IMU prediction from
    the current estimate of frame j and the whole problem is solved again (warm start). on_frame(n, states)
    is called after each solve with the n frames so far. Preintegrated methods only. init_biases,
    bias_prior: as solve_one_off (the first few frames leave the biases unobservable: use a prior)."""
    if method not in ("euler", "manifold"):
        raise ValueError("solve_incremental: method must be 'euler' or 'manifold'")
    options = options or solver_options()
    start = initial_start(seq, init_biases)
    t0 = time.perf_counter()
    problem = Problem(seq.vision)
    problem.add_keyframe(start)
    _add_priors(problem, start, bias_prior)
    _add_frame_observations(problem, seq, 0, 0)
    reports = []
    solve_time = 0.0
    for j in range(seq.num_frames - 1):
        xj = problem.state(j)
        factor = _preintegrated_factor(method, seq, j, start.bias_acc, start.bias_gyro)
        a, b = seq.frames[j], seq.frames[j + 1]
        pred = dead_reckoning(seq, xj, a, b)[-1]
        problem.add_keyframe(pred)
        problem.add_factor(factor)
        problem.add_factor(BiasRandomWalkFactor(j, j + 1, float(np.sum(seq.imu_between(j)[2])), seq.params))
        _add_frame_observations(problem, seq, j + 1, j + 1)
        rep = solve(problem, options)
        reports.append(rep)
        solve_time += rep.time_s
        if on_frame is not None:
            on_frame(j + 2, [problem.state(k) for k in range(j + 2)])
    states = [problem.state(k) for k in range(seq.num_frames)]
    est = Estimate(method + "-incremental", states, time.perf_counter() - t0, solve_time, reports,
                   problem.num_keyframes, _peak_rss_mb())
    est.errors = frame_errors(seq, states)
    return est


def frame_errors(seq: LiuSequence, states: list) -> dict:
    """RMS errors over the image frames: position [m], rotation [rad], velocity [m/s], and the largest
    position error [m]; dX = the RMS of the stacked [rotation, position, velocity] errors."""
    n = len(states)
    dp = np.array([states[j].p - seq.p[seq.frames[j]] for j in range(n)])
    dv = np.array([states[j].v - seq.v[seq.frames[j]] for j in range(n)])
    dr = np.array([so3_log(seq.R[seq.frames[j]].T @ states[j].R) for j in range(n)])
    sq = lambda e: float(np.sqrt(np.mean(np.sum(e * e, axis=1))))
    return {"position": sq(dp), "rotation": sq(dr), "velocity": sq(dv), "max_position": float(np.max(np.linalg.norm(dp, axis=1))),
                "dX": float(np.sqrt(np.mean(np.sum(np.hstack([dr, dp, dv]) ** 2, axis=1))))}
