"""Tracked features against the true projection of the tracked surface points (rendered sequences).

Tolerances have margin over the values measured here (radtan / equidistant): 0.056 / 0.051 px one frame
after detection, 0.15 / 0.14 px median up to 10 frames, 0.39 / 0.33 px median and 1.56 / 1.35 px 95th
percentile overall, 0.00 / 0.02 % gross outliers, median track length 17 / 31 frames (with 15 x 15 KLT
windows and RANSAC inliers in normalized units: 0.066 / 0.058, 0.16 / 0.16, 0.43 / 0.37, 1.8 / 1.6 px,
0.3 / 0.2 %, 13 / 14 frames). Asserted:
- one frame after detection the median error is below 0.15 px (KLT on noisy 8-bit renders);
- over tracks up to 10 frames old the median error is below 0.3 px, and over all observations the median
  is below 0.7 px and the 95th percentile below 2.5 px (translational KLT drifts as the patch deforms);
- gross outliers (> 3 px, or a point that left the view but is still tracked) stay below 1.5 %;
- tracks are long enough to triangulate: median length >= 10 frames over a 2-3 s sweep.
"""

from __future__ import annotations

import numpy as np
import pytest
from frontend_scene import run
from previo.frontend import FrontendConfig
from previo.sim.render_truth import track_accuracy

pytestmark = pytest.mark.slow  # the whole module: see the slow marker in pyproject.toml


@pytest.mark.parametrize("scene_name", ["radtan_scene", "equidistant_scene"])
def test_track_accuracy_against_true_projection(scene_name, request):
    scene = request.getfixturevalue(scene_name)
    out = run(scene)
    acc = track_accuracy(scene.renderer, scene.R_WB, scene.p_WB, out)
    assert len(acc.errors) > 1500
    assert acc.median_error(max_age=2) < 0.15
    assert acc.median_error(max_age=10) < 0.3
    assert acc.median_error() < 0.7
    assert acc.percentile(95) < 2.5
    assert acc.outlier_rate(3.0) < 0.015
    assert np.median(acc.track_lengths) >= 10


def test_statistics_account_for_every_track(radtan_scene):
    out = run(radtan_scene)
    prev = None
    for fr in out:
        s = fr.stats
        assert s.total == len(fr) and len(fr) <= FrontendConfig().max_features
        assert fr.normalized.shape == fr.pixels.shape == (len(fr), 2)
        assert len(np.unique(fr.ids)) == len(fr)
        if prev is not None:
            # Tracks of the previous frame are continued or ended for a stated reason.
            assert s.tracked + s.lost_klt + s.rejected_fb + s.rejected_ransac + s.reset == len(prev)
            assert set(fr.ids[fr.track_lengths > 1]) <= set(prev.ids)
        prev = fr
    assert out[0].is_keyframe and out[0].stats.keyframe_reason == "first"
    assert sum(fr.is_keyframe for fr in out) >= 4  # the sweep makes parallax


def test_normalized_coordinates_are_the_undistorted_pixels(radtan_scene):
    fr = run(radtan_scene)[20]
    cam = radtan_scene.calibration.camera
    np.testing.assert_allclose(cam.normalized_to_pixel(fr.normalized), fr.pixels, atol=1e-6)


def test_tracking_through_motion_blur():
    """20 ms exposure (3 sub-poses) on the sweep: blur is centred on the frame time, so tracks stay on the
    true projection (measured with 5 sub-poses over 2 s: median 0.43 px, p95 1.5 px, 0.3 % outliers)."""
    from frontend_scene import looking_around, make_scene
    from previo.datasets.calibration import Calibration

    scene = make_scene(Calibration.euroc_default(), looking_around(1.0), np.arange(20) * 0.05, exposure_s=0.02,
                       blur_samples=3)
    out = run(scene)
    acc = track_accuracy(scene.renderer, scene.R_WB, scene.p_WB, out)
    assert min(fr.stats.tracked for fr in out[1:]) > 100
    assert acc.median_error() < 0.6 and acc.percentile(95) < 2.5 and acc.outlier_rate(3.0) < 0.015
