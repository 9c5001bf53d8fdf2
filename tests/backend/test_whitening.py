"""Per-observation whitening for pixel noise through the lens distortion (backend.pixel_whitening,
Observation::W): W r / sigma is the residual in pixel sigmas to first order, the solver's cost uses it,
and bad whitening is rejected."""

from __future__ import annotations

import numpy as np
import pytest

from previo.backend import (FixedLagSmoother, KeyframeState, Problem, SolverOptions, pixel_whitening, solve,
                            vision_options)
from previo.datasets import CameraModel
from previo.datasets.camera import EUROC_CAM0

FOCAL = 458.0


def test_whitening_maps_normalized_errors_to_pixels():
    rng = np.random.default_rng(0)
    uv = rng.uniform([-0.9, -0.6], [0.9, 0.6], (50, 2))
    for fisheye in (False, True):
        cam = CameraModel(EUROC_CAM0.intrinsics, "equidistant", (0.1, -0.02, 0.003, -0.001)) if fisheye else EUROC_CAM0
        W = pixel_whitening(cam, FOCAL, uv)
        d = 1e-6 * rng.standard_normal((50, 2))
        pix = cam.normalized_to_pixel(uv + d) - cam.normalized_to_pixel(uv)
        # W d * FOCAL is the pixel offset (first order; second order ~1e-12 px here)
        assert np.abs(np.einsum("nij,nj->ni", W, d) * FOCAL - pix).max() < 1e-9
    assert np.abs(pixel_whitening(CameraModel((FOCAL, FOCAL, 0, 0)), FOCAL, uv) - np.eye(2)).max() < 1e-15


def test_problem_cost_is_the_pixel_reprojection_error():
    """A landmark (landmark model, point held at the truth) seen from two poses with ~0.1 px errors: with W the
    cost is 1/2 sum |pixel error|^2 / sigma_px^2 (sigma_px = 1) to first order (measured within 2e-3)."""
    T = np.eye(4)
    vo = vision_options(T, 1.0 / FOCAL, model="landmark", loss="none")
    p = Problem(vo)
    x0 = KeyframeState(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    x1 = KeyframeState(np.eye(3), np.array([0.3, 0.0, 0.0]), np.zeros(3), np.zeros(3), np.zeros(3))
    p.add_keyframe(x0)
    p.add_keyframe(x1)
    pt = np.array([1.5, 0.8, 2.0])
    rng = np.random.default_rng(1)
    err_px = []
    for k, x in enumerate((x0, x1)):
        xn = (pt - x.p)[:2] / (pt - x.p)[2]
        obs = xn + 2e-4 * rng.standard_normal(2)
        W = pixel_whitening(EUROC_CAM0, FOCAL, obs[None])[0]
        p.add_observation(7, k, obs, W)
        err_px.append(EUROC_CAM0.normalized_to_pixel(xn[None])[0] - EUROC_CAM0.normalized_to_pixel(obs[None])[0])
    p.set_landmark_point(7, pt)
    o = SolverOptions()
    o.max_iterations = 0
    solve(p, o)  # activates the landmark at its point without moving anything
    expected = 0.5 * sum(float(e @ e) for e in err_px)
    assert p.cost() == pytest.approx(expected, rel=2e-3)


def test_bad_whitening_is_rejected():
    T = np.eye(4)
    p = Problem(vision_options(T, 1.0 / FOCAL))
    p.add_keyframe(KeyframeState(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)))
    with pytest.raises(ValueError, match="not finite and invertible"):
        p.add_observation(1, 0, np.zeros(2), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="not finite and invertible"):
        p.add_observation(1, 0, np.zeros(2), np.full((2, 2), np.nan))
    with pytest.raises(ValueError, match=r"shape \(N, 2, 2\)"):
        p.add_observations(0, np.array([1, 2]), np.zeros((2, 2)), np.ones((1, 2, 2)))
    s = FixedLagSmoother(vision_options(T, 1.0 / FOCAL))
    x0 = KeyframeState(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="not finite and invertible"):
        s.initialize(0.0, x0, np.eye(15) * 1e-4, np.array([1]), np.zeros((1, 2)), np.zeros((1, 2, 2)))
