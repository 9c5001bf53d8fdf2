"""Levenberg-Marquardt reaches the minimum that Gauss-Newton reaches, in both landmark models, from a
poor start (the closed-form in-motion start of euroc-like, 1 deg and 0.1 m/s off): regressions of two
bugs. (1) The predicted decrease of the landmark model used the reduced gradient next to the landmarks'
own terms, so the gain ratio was wrong and LM stopped at 2.5x the minimum cost on exact data. (2) The
structureless points were re-triangulated without the robust loss while the cost used it, so with
outliers every step looked like an increase and LM never moved (cost 6176 against 3396)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from previo.backend import ImuStream, KeyframeState, SolverOptions, batch_problem, frames_of, solve
from previo.geometry import so3_exp
from previo.sim import scenario, simulate


def _window(exact: bool, frames: int):
    """A window of `frames` frames from 2 s into euroc-like seed 3 (outliers unless exact), states
    propagated by the IMU from the truth perturbed by 1 deg of roll, 0.1 m/s and zero biases."""
    s = scenario("euroc-like", 3, 4.0)
    if exact:
        s = dataclasses.replace(s, bias_acc0=np.zeros(3), bias_gyro0=np.zeros(3),
                                vision=dataclasses.replace(s.vision, outlier_fraction=0.0))
    d = simulate(s, imu_noise=not exact, camera_noise=not exact)
    t0 = d.imu.t_ns[0] + 2_000_000_000
    fr = [f for f in frames_of(d.tracks) if f[0] >= t0][:frames]
    gt = d.ground_truth
    k = int(np.searchsorted(gt.t_ns, fr[0][0]))
    from previo.geometry.rotations import quat_to_rot

    R0 = quat_to_rot(gt.q[k]) @ so3_exp(np.radians([1.0, 0.0, 0.0]))
    xs = [KeyframeState(R0, gt.p[k], gt.v[k] + 0.1, np.zeros(3), np.zeros(3))]
    st = ImuStream(d.imu.t_ns, d.imu.acc, d.imu.gyro)
    for a, b in zip(fr[:-1], fr[1:], strict=False):
        x = xs[-1]
        pim = st.preintegrate(d.calibration.imu, a[0], b[0], x.bias_acc, x.bias_gyro)
        xs.append(KeyframeState(*pim.predict(x.R, x.p, x.v, x.bias_acc, x.bias_gyro), x.bias_acc, x.bias_gyro))
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = d.calibration.R_BC, d.calibration.t_BC
    # Gauge (position, yaw) tight; tilt 0.1 rad, velocity 1 m/s, biases loose.
    P0 = np.diag([0.1**2, 0.1**2, 1e-6] + [1e-6] * 3 + [1.0] * 3 + [0.05**2] * 3 + [0.02**2] * 3)
    return d, T, fr, xs, P0


def _solve(d, T, fr, xs, P0, model, gauss_newton):
    p, _ = batch_problem(d.calibration.imu, T, d.imu.t_ns, d.imu.acc, d.imu.gyro, fr, xs, P0, model=model)
    o = SolverOptions()
    o.max_iterations = 60
    o.gauss_newton = gauss_newton
    return solve(p, o)


@pytest.mark.parametrize("model", ["landmark", "structureless"])
def test_lm_reaches_the_gauss_newton_minimum_on_exact_data(model):
    w = _window(exact=True, frames=10)
    lm, gn = _solve(*w, model, False), _solve(*w, model, True)
    print(f"{model}: LM {lm.final_cost:.6f} ({lm.iterations} steps), GN {gn.final_cost:.6f}")
    assert lm.status.name == "CONVERGED" and lm.final_cost < 1e-3 * lm.initial_cost
    assert lm.final_cost == pytest.approx(gn.final_cost, rel=1e-3)


# Measured: structureless 7559.7 -> 3674.1 with 243 active landmarks, landmark model 7559.7 -> 3646.9 with 241
# (two points turned degenerate on the way, and their cost left the sum): the costs agree to 1%, where the bug
# left them 80% apart.
def test_structureless_and_landmark_models_reach_the_same_cost_with_outliers():
    w = _window(exact=False, frames=20)
    s, lmk = _solve(*w, "structureless", False), _solve(*w, "landmark", False)
    print(f"with outliers: structureless {s.initial_cost:.1f} -> {s.final_cost:.1f} ({s.active_landmarks} active), "
          f"landmark {lmk.initial_cost:.1f} -> {lmk.final_cost:.1f} ({lmk.active_landmarks} active)")
    assert s.final_cost < 0.98 * s.initial_cost
    assert s.final_cost == pytest.approx(lmk.final_cost, rel=1e-2)
