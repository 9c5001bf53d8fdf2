"""Factor values against gtsam 4.3.0 on the same inputs, and the Python API's input checks.

Jacobians are checked against central differences in C++ (cpp/tests/graph/factor_jacobians_test.cc);
here the residual values are compared with gtsam's independent implementation."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from previo import ImuParams, PreintegratedImu
from previo.backend import (BiasRandomWalkFactor, ImuFactor, KeyframeState, PriorFactor, Problem, SolverOptions,
                            Vio, solve, vision_options)
from previo.backend.gtsam_reference import pim_params
from previo.geometry import so3_exp

X, V, B, L = gtsam.symbol_shorthand.X, gtsam.symbol_shorthand.V, gtsam.symbol_shorthand.B, gtsam.symbol_shorthand.L
PARAMS = ImuParams(1.7e-4, 2.0e-3, 1.9e-5, 3.0e-3)


def _values(xs):
    v = gtsam.Values()
    for k, x in enumerate(xs):
        v.insert(X(k), gtsam.Pose3(gtsam.Rot3(x.R), x.p))
        v.insert(V(k), np.asarray(x.v))
        v.insert(B(k), gtsam.imuBias.ConstantBias(x.bias_acc, x.bias_gyro))
    return v


def test_imu_factor_error_matches_gtsam():
    """Same samples, same bias linearization point; gtsam's tangent-space preintegration differs from the
    manifold one at second order, so chi^2 values agree to 1e-3 relative over residuals of several sigma."""
    rng = np.random.default_rng(0)
    ba0, bg0 = rng.normal(0, 0.05, 3), rng.normal(0, 0.005, 3)
    acc = rng.normal(0, 1.0, (40, 3)) + [0, 0, 9.81]
    gyro = rng.normal(0, 0.3, (40, 3))
    ours = PreintegratedImu(PARAMS, ba0, bg0)
    ours.integrate_batch(acc, gyro, 0.005)
    theirs = gtsam.PreintegratedImuMeasurements(pim_params(PARAMS), gtsam.imuBias.ConstantBias(ba0, bg0))
    for a, w in zip(acc, gyro, strict=False):
        theirs.integrateMeasurement(a, w, 0.005)
    f_ours = ImuFactor(0, 1, ours)
    f_gtsam = gtsam.ImuFactor(X(0), V(0), X(1), V(1), B(0), theirs)
    for trial in range(10):
        xi = KeyframeState(so3_exp(rng.normal(0, 1, 3)), rng.normal(0, 1, 3), rng.normal(0, 1, 3),
                           ba0 + rng.normal(0, 0.01, 3), bg0 + rng.normal(0, 0.001, 3))
        Rj, pj, vj = ours.predict(xi.R, xi.p, xi.v, xi.bias_acc, xi.bias_gyro)
        d = rng.normal(0, 1, 9) * np.r_[[3e-4] * 3, [3e-4] * 3, [1e-3] * 3]
        xj = KeyframeState(Rj @ so3_exp(d[:3]), pj + Rj @ d[3:6], vj + d[6:], xi.bias_acc, xi.bias_gyro)
        e_ours = 0.5 * np.sum(f_ours.residual([xi, xj]) ** 2)
        e_gtsam = f_gtsam.error(_values([xi, xj]))
        assert e_ours > 1.0  # residuals of several sigma: the comparison is not of two zeros
        assert e_ours == pytest.approx(e_gtsam, rel=1e-3)


def test_bias_and_projection_errors_match_gtsam():
    rng = np.random.default_rng(1)
    xs = [KeyframeState(so3_exp(rng.normal(0, 1, 3)), rng.normal(0, 1, 3), rng.normal(0, 1, 3), rng.normal(0, 0.1, 3),
                        rng.normal(0, 0.01, 3)) for _ in range(2)]
    f = BiasRandomWalkFactor(0, 1, 0.1, PARAMS)
    s = np.r_[[PARAMS.accel_random_walk * np.sqrt(0.1)] * 3, [PARAMS.gyro_random_walk * np.sqrt(0.1)] * 3]
    g = gtsam.BetweenFactorConstantBias(B(0), B(1), gtsam.imuBias.ConstantBias(), gtsam.noiseModel.Diagonal.Sigmas(s))
    assert 0.5 * np.sum(f.residual(xs) ** 2) == pytest.approx(g.error(_values(xs)), rel=1e-12)

    # One observation through the problem's cost (landmark model, no loss) vs GenericProjectionFactor.
    T_BC = np.eye(4)
    T_BC[:3, :3] = so3_exp(np.array([0.1, -1.4, 0.3]))
    T_BC[:3, 3] = [0.05, -0.02, 0.01]
    sigma = 1.0 / 460
    x = xs[0]
    p_C = np.array([0.3, -0.2, 3.0])
    p_W = x.R @ (T_BC[:3, :3] @ p_C + T_BC[:3, 3]) + x.p
    uv = p_C[:2] / p_C[2] + [0.004, -0.003]
    prob = Problem(vision_options(T_BC, sigma, model="landmark", loss="none"))
    prob.add_keyframe(x)
    prob.add_keyframe(xs[1])
    prob.add_observation(7, 0, uv)
    prob.set_landmark_point(7, p_W)
    gf = gtsam.GenericProjectionFactorCal3_S2(uv, gtsam.noiseModel.Isotropic.Sigma(2, sigma), X(0), L(7),
                                             gtsam.Cal3_S2(1, 1, 0, 0, 0), gtsam.Pose3(gtsam.Rot3(T_BC[:3, :3]), T_BC[:3, 3]))
    vals = _values(xs)
    vals.insert(L(7), p_W)
    # A single view is not an active landmark: add an exact second view 0.5 m to the camera's right.
    x1 = KeyframeState(x.R, x.p + x.R @ T_BC[:3, :3] @ np.array([0.5, 0.0, 0.0]), x.v, x.bias_acc, x.bias_gyro)
    prob.set_state(1, x1)
    p_C2 = p_C - [0.5, 0.0, 0.0]
    prob.add_observation(7, 1, p_C2[:2] / p_C2[2])
    assert gf.error(vals) > 1.0
    opt = SolverOptions()
    opt.max_iterations = 0  # linearize (activates the landmark) and report the cost at the given values
    assert solve(prob, opt).initial_cost == pytest.approx(gf.error(vals), rel=1e-9)


def test_prior_factor_and_bad_input():
    x = KeyframeState()
    with pytest.raises(ValueError, match="sigmas must be > 0"):
        PriorFactor.pose(0, x, 0.0, 1.0)
    with pytest.raises(ValueError, match="positive definite"):
        PriorFactor.from_covariance(0, x, -np.eye(15))
    p = Problem(vision_options(np.eye(4), 0.002))
    p.add_keyframe(x)
    with pytest.raises(ValueError, match="keyframe 3 does not exist"):
        p.add_factor(PriorFactor.pose(3, x, 0.1, 0.1))
    with pytest.raises(ValueError, match="landmark 5: keyframe 2 does not exist"):
        p.add_observation(5, 2, np.zeros(2))
    p.add_observation(5, 0, np.zeros(2))
    with pytest.raises(ValueError, match="observed twice in keyframe 0"):
        p.add_observation(5, 0, np.zeros(2))
    with pytest.raises(ValueError, match="non-finite uv"):
        p.add_observation(6, 0, np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="empty preintegration"):
        ImuFactor(0, 1, PreintegratedImu(PARAMS))
    with pytest.raises(ValueError, match="T_BC must be 4x4"):
        vision_options(np.eye(3), 0.002)
    with pytest.raises(ValueError, match="model must be one of"):
        Vio(PARAMS, np.eye(4), model="sparse")
