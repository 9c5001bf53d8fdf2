"""Trajectories: exact derivatives (central differences, on the manifold for R), piecewise exactness,
the documented scenario properties (room, speeds, rates, special motions)."""

from __future__ import annotations

import numpy as np
import pytest
from previo.geometry.rotations import so3_exp, so3_log
from previo.sim import (
    SCENARIOS,
    PiecewiseTrajectory,
    Signal,
    SmoothTrajectory,
    discretize,
    scenario,
)
from previo.sim.scenarios import R_LOOK

SMOOTH = [n for n in SCENARIOS if n != "martinelli-vi"]


def _check_derivatives(traj, t, tol_v, tol_w):
    h = 1e-5
    s, sp, sm = traj.evaluate(t), traj.evaluate(t + h), traj.evaluate(t - h)
    np.testing.assert_allclose((sp.p - sm.p) / (2 * h), s.v, atol=tol_v)
    np.testing.assert_allclose((sp.v - sm.v) / (2 * h), s.a, atol=tol_v)
    # body rate: right perturbation, R(t+h) = R(t) Exp(omega h)
    w = (so3_log(np.swapaxes(s.R, 1, 2) @ sp.R) - so3_log(np.swapaxes(s.R, 1, 2) @ sm.R)) / (2 * h)
    np.testing.assert_allclose(w, s.omega, atol=tol_w)


@pytest.mark.parametrize("name", SMOOTH)
def test_scenario_derivatives_are_exact(name):
    s = scenario(name, seed=3, duration=20.0)
    t = np.random.default_rng(1).uniform(0.1, 19.9, 50)
    # central differences with h = 1e-5 are accurate to ~1e-8 on these smooth signals
    _check_derivatives(s.trajectory, t, 1e-7, 1e-7)


def test_signal_ramp_is_c2_and_still_before():
    sig = Signal([1.0, 2.0, 3.0], c1=[0.3, 0, 0], amp=[[1, 1, 1]], freq=[[2, 3, 4]], phase=[[0.1, 0.2, 0.3]],
                 ramp_start=2.0, ramp_length=1.5)
    f, df, ddf = sig(np.array([0.0, 1.0, 1.999999]))
    np.testing.assert_allclose(f, [[1, 2, 3]] * 3, atol=1e-12)
    np.testing.assert_allclose(df, 0, atol=1e-12)
    np.testing.assert_allclose(ddf, 0, atol=1e-12)
    # continuity of f, f', f'' across both ends of the ramp
    for t0 in (2.0, 3.5):
        a, b = sig(np.array([t0 - 1e-9])), sig(np.array([t0 + 1e-9]))
        for x, y in zip(a, b, strict=False):
            np.testing.assert_allclose(x, y, atol=1e-6)


def test_piecewise_trajectory_is_exact_between_knots():
    rng = np.random.default_rng(0)
    t = np.cumsum(np.r_[0, rng.uniform(0.005, 0.02, 50)])
    a, w = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    tr = PiecewiseTrajectory.from_inputs(t, so3_exp(np.array([0.1, 0.2, 0.3])), np.zeros(3), np.ones(3), a, w)
    mid = 0.5 * (t[:-1] + t[1:])
    _check_derivatives(tr, mid, 1e-8, 1e-8)
    # evaluation at a knot gives the knot state and the segment starting there
    s = tr.evaluate(t[:-1])
    np.testing.assert_allclose(s.R, tr.R[:-1], atol=1e-15)
    np.testing.assert_array_equal(s.a, a)
    # continuity: the end of segment k is the start of k+1
    end = tr.evaluate(t[1:-1] - 1e-12)
    np.testing.assert_allclose(end.p, tr.p[1:-1], atol=1e-11)
    # discretize on the same knots recovers the same trajectory
    d = discretize(tr, t)
    np.testing.assert_allclose(d.omega, w, atol=1e-9)
    np.testing.assert_allclose(d.a, a, atol=1e-9)
    np.testing.assert_allclose(d.p, tr.p, atol=1e-12)


def test_discretize_keeps_R_v_and_position_error_is_second_order():
    s = scenario("euroc-like", seed=1, duration=20.0)
    errs = []
    for dt in (0.01, 0.005):
        t = np.arange(0, 20.0 + dt / 2, dt)
        d = discretize(s.trajectory, t)
        ref = s.trajectory.evaluate(t)
        np.testing.assert_array_equal(d.v, ref.v)
        np.testing.assert_array_equal(d.R, ref.R)
        errs.append(np.abs(d.p - ref.p).max())
    # trapezoid error of integrating v: O(dt^2) globally; halving dt divides it by ~4
    assert errs[1] < 1e-4
    assert 3.0 < errs[0] / errs[1] < 5.0


@pytest.mark.parametrize("seed", range(4))
def test_euroc_like_flight_matches_the_issue(seed):
    s = scenario("euroc-like", seed=seed)
    st = s.trajectory.evaluate(np.linspace(0, s.duration, 6001))
    speed = np.linalg.norm(st.v, axis=1).max()
    rate = np.linalg.norm(st.omega, axis=1).max()
    assert 1.0 < speed < 2.2, speed  # "speeds up to ~2 m/s"
    assert 1.0 < rate < 1.6, rate  # "rates up to ~1.5 rad/s"
    # inside the 6 x 6 x 3 m room, at least 1 m from the walls
    assert np.all(np.abs(st.p[:, :2]) < 2.0) and np.all((st.p[:, 2] > 0.5) & (st.p[:, 2] < 2.5))
    # looking at the walls: the camera axis (body z) stays within 0.3 rad of horizontal
    cam_axis = st.R[:, :, 2]
    assert np.all(np.abs(cam_axis[:, 2]) < np.sin(0.3))


def test_standstill_start_is_still_for_four_seconds():
    s = scenario("standstill-start", seed=2)
    st = s.trajectory.evaluate(np.linspace(0, 4.0, 801))
    np.testing.assert_array_equal(st.v, 0)
    np.testing.assert_array_equal(st.omega, 0)
    np.testing.assert_array_equal(st.p, np.broadcast_to(st.p[0], st.p.shape))
    later = s.trajectory.evaluate(np.linspace(7, 20, 100))
    assert np.linalg.norm(later.v, axis=1).max() > 0.5


def test_special_motions():
    t = np.linspace(0, 10, 101)
    cv = scenario("constant-velocity").trajectory.evaluate(t)
    np.testing.assert_array_equal(cv.a, 0)
    np.testing.assert_array_equal(cv.omega, 0)
    np.testing.assert_allclose(cv.v, np.broadcast_to(cv.v[0], cv.v.shape), atol=0)
    assert np.linalg.norm(cv.v[0]) > 0.1
    ca = scenario("constant-acceleration").trajectory.evaluate(t)
    np.testing.assert_array_equal(ca.a, np.broadcast_to(ca.a[0], ca.a.shape))
    np.testing.assert_array_equal(ca.omega, 0)
    assert np.linalg.norm(ca.a[0]) > 0.05
    pr = scenario("pure-rotation").trajectory.evaluate(t)
    np.testing.assert_array_equal(pr.v, 0)
    assert np.linalg.norm(pr.omega, axis=1).max() > 0.5
    fe = scenario("figure-eight").trajectory
    np.testing.assert_allclose(fe.evaluate(t).p, fe.evaluate(t + 12.0).p, atol=1e-12)  # closed, period 12 s
    assert scenario("long-run").duration == 3600.0


def test_look_rotation_is_a_rotation():
    assert np.allclose(R_LOOK @ R_LOOK.T, np.eye(3)) and np.isclose(np.linalg.det(R_LOOK), 1.0)


def test_smooth_trajectory_base_rotation_maps_rates():
    ang = Signal([0.2, 0.1, -0.3], c1=[0.5, 0.2, -0.1])
    tr = SmoothTrajectory(Signal([0.0, 0.0, 0.0]), ang, 5.0, R_LOOK)
    _check_derivatives(tr, np.array([0.5, 1.7, 3.3]), 1e-8, 1e-7)
