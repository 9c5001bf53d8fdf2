"""Batch smoothing of a simulated EuRoC-like flight (15 s, 200 Hz IMU, 10 Hz keyframes, ~40 features,
1 px noise) against gtsam 4.3.0's Levenberg-Marquardt on the same measurements and initial values:
projection factors with landmark variables vs our landmark model, smart factors vs our structureless
model. The 60 s / 601-keyframe race is bench/bench_backend.py."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from previo.backend import Vio, batch_problem, solve
from previo.backend import gtsam_reference as ref
from previo.datasets import Trajectory
from previo.geometry.rotations import rot_to_quat
from previo.eval.metrics import ate

from simdata import P0, simulate, truth_state

KF_EVERY = 2  # 20 Hz camera -> 10 Hz keyframes


def _traj(xs, t):
    return Trajectory(t, np.array([x.p for x in xs]), rot_to_quat(np.array([x.R for x in xs])))


@pytest.fixture(scope="module")
def problem_data():
    d, T = simulate(seed=1, duration=15.0)
    x0 = truth_state(d.ground_truth, 0)
    res = Vio(d.calibration.imu, T, loss="none", keyframe_every=KF_EVERY).run(d.imu.t_ns, d.imu.acc, d.imu.gyro,
                                                                              d.tracks, x0, P0)
    return d, T, res.causal_states  # causal fixed-lag estimates: the initial values of both solvers


@pytest.mark.parametrize("model,vision", [("landmark", "projection"), ("structureless", "smart")])
def test_batch_ate_matches_gtsam(problem_data, model, vision):
    d, T, init = problem_data
    gt, imu = d.ground_truth, d.imu
    p, t_kf = batch_problem(d.calibration.imu, T, imu.t_ns, imu.acc, imu.gyro, d.tracks, init, P0, model=model,
                            loss="none", keyframe_every=KF_EVERY)
    landmarks = p.triangulate_landmarks() if vision == "projection" else None
    rep = solve(p)
    assert rep.status.name in ("CONVERGED", "NO_DECREASE"), rep
    assert rep.final_cost < 1e-2 * rep.initial_cost
    ours = ate(_traj(p.states, t_kf), gt).rmse

    graph, values = ref.build_graph(d.calibration.imu, T, imu.t_ns, imu.acc, imu.gyro, d.tracks, init, P0,
                                    1.0 / 458.0, vision=vision, landmarks=landmarks, keyframe_every=KF_EVERY)
    out = gtsam.LevenbergMarquardtOptimizer(graph, values, gtsam.LevenbergMarquardtParams()).optimize()
    theirs = ate(_traj(ref.states_from_values(out, len(init)), t_kf), gt).rmse
    print(f"{model}: previo ATE {ours * 100:.3f} cm ({rep.time_s:.3f} s), gtsam {vision} {theirs * 100:.3f} cm")
    assert ours <= 1.05 * theirs
    assert ours < 0.02  # and both are good: 1 px noise, 15 s
