"""Stereo matching into EuRoC cam1 (calibration read from ../shared/data cam1/sensor.yaml): matches agree
with the true projection of the left feature's surface point into the right camera, most features are
matched, and a wrong extrinsic is caught by the epipolar check. Measured here: 98.8 % of the features
matched, median error 0.07 px, 95th percentile 0.21 px, none above 3 px; with the right camera moved by
5 cm, 30 of 147 matched and 117 rejected."""

from __future__ import annotations

import numpy as np
import pytest
from frontend_scene import looking_around

from previo.datasets.calibration import Calibration, read_camera_yaml
from previo.frontend import Frontend
from previo.sim.render import Renderer, Room, RoomTexture, render_frames

pytestmark = pytest.mark.slow  # the whole module: see the slow marker in pyproject.toml


def _stereo_frames(shared_data, n=8):
    cam1, T_BC1, rate = read_camera_yaml(shared_data / "euroc" / "V1_01_easy" / "mav0" / "cam1" / "sensor.yaml")
    left = Calibration.euroc_default()
    right = Calibration(cam1, T_BC1, rate)
    texture = RoomTexture(Room(), seed=2)
    rl, rr = Renderer(left, texture=texture), Renderer(right, texture=texture)
    traj = looking_around(1.0)
    times = np.arange(n) * 0.05
    fl = list(render_frames(rl, traj, times, seed=2))
    fr = list(render_frames(rr, traj, times, seed=3))
    return left, right, rl, rr, traj.evaluate(times), fl, fr


def test_stereo_matches_follow_the_true_geometry(shared_data):
    left, right, rl, rr, s, fl, fr = _stereo_frames(shared_data)
    fe = Frontend(left, right=right)
    errors, matched, total = [], 0, 0
    for k, ((t, il), (_, ir)) in enumerate(zip(fl, fr, strict=False)):
        out = fe.process(t, il, image_right=ir)
        m = np.isfinite(out.right_pixels[:, 0])
        assert out.stats.stereo_matched == m.sum()
        X = rl.surface_points(s.R[k], s.p[k], out.pixels[m])
        uv, vis = rr.project(s.R[k], s.p[k], X)
        errors.append(np.linalg.norm(uv[vis] - out.right_pixels[m][vis], axis=1))
        np.testing.assert_allclose(right.camera.normalized_to_pixel(out.right_normalized[m]), out.right_pixels[m],
                                   atol=1e-6)
        matched += m.sum()
        total += len(out)
    e = np.concatenate(errors)
    assert matched > 0.9 * total
    assert np.median(e) < 0.2 and np.percentile(e, 95) < 0.6 and np.mean(e > 3.0) < 0.01


def test_a_wrong_extrinsic_fails_the_epipolar_check(shared_data):
    left, right, _, _, _, fl, fr = _stereo_frames(shared_data, n=1)
    T_bad = right.T_BC.copy()
    T_bad[:3, 3] += np.array([0.0, 0.0, 0.05])  # the right camera 5 cm off along body z
    bad = Calibration(right.camera, T_bad, 20.0)
    good_out = Frontend(left, right=right).process(fl[0][0], fl[0][1], image_right=fr[0][1])
    bad_out = Frontend(left, right=bad).process(fl[0][0], fl[0][1], image_right=fr[0][1])
    assert bad_out.stats.stereo_rejected > 3 * max(good_out.stats.stereo_rejected, 5)
    assert bad_out.stats.stereo_matched < 0.6 * good_out.stats.stereo_matched
