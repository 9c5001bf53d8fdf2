"""Black, frozen and dropped frames, a fast rotation burst, a vehicle that never moves, bad input:
no crash, clear statistics, and tracking resumes where it can."""

from __future__ import annotations

import numpy as np
import pytest
from frontend_scene import run
from previo.frontend import Frontend, FrontendConfig
from previo.sim.render_truth import track_accuracy

pytestmark = pytest.mark.slow  # the whole module: see the slow marker in pyproject.toml


def test_black_frames_are_skipped_and_tracking_resumes(radtan_scene):
    frames = list(radtan_scene.frames)
    for k in (20, 21, 22):
        frames[k] = (frames[k][0], np.zeros_like(frames[k][1]))
    out = run(radtan_scene, frames=frames)
    for k in (20, 21, 22):
        assert "black" in out[k].stats.flags and len(out[k]) == 0 and out[k].stats.skipped
        assert not out[k].is_keyframe
    # Frame 23 is tracked from frame 19 (0.2 s, within max_gap_s): most tracks survive.
    s = out[23].stats
    assert s.tracked >= 0.6 * len(out[19]) and "reset" not in s.flags
    assert set(out[23].ids[out[23].track_lengths > 1]) <= set(out[19].ids)
    acc = track_accuracy(radtan_scene.renderer, radtan_scene.R_WB, radtan_scene.p_WB, out)
    assert acc.outlier_rate(3.0) < 0.015


def test_a_long_blackout_resets_the_tracks(radtan_scene):
    frames = list(radtan_scene.frames)
    for k in range(10, 25):  # 0.75 s > max_gap_s = 0.5 s
        frames[k] = (frames[k][0], np.zeros_like(frames[k][1]))
    out = run(radtan_scene, frames=frames)
    s = out[25].stats
    assert "reset" in s.flags and s.reset == len(out[9]) and s.tracked == 0
    assert s.new > 100 and out[25].is_keyframe and s.keyframe_reason == "reset"
    assert not (set(out[25].ids) & set(out[9].ids))


def test_frozen_frames_are_skipped(radtan_scene):
    frames = list(radtan_scene.frames)
    for k in (30, 31):
        frames[k] = (frames[k][0], frames[29][1].copy())
    out = run(radtan_scene, frames=frames)
    for k in (30, 31):
        assert out[k].stats.flags == ("frozen",) and len(out[k]) == 0
    assert out[32].stats.tracked >= 0.6 * len(out[29])


def test_dropped_frames_are_flagged_and_bridged(radtan_scene):
    keep = [k for k in range(len(radtan_scene.frames)) if not 20 <= k < 24]  # 0.25 s without images
    frames = [radtan_scene.frames[k] for k in keep]
    hints_all = radtan_scene.hints()
    # The rotation hint of a frame after the gap is the product over the dropped interval.
    hints, acc_R = [], None
    for k in range(len(radtan_scene.frames)):
        h = hints_all[k]
        acc_R = h if acc_R is None or h is None else acc_R @ h
        if k in keep:
            hints.append(acc_R if k else None)
            acc_R = np.eye(3)
    out = run(radtan_scene, frames=frames, hints=hints)
    i = keep.index(24)
    assert "gap" in out[i].stats.flags and sum("gap" in f.stats.flags for f in out) == 1
    assert out[i].stats.tracked >= 0.5 * len(out[i - 1])
    R, p = radtan_scene.R_WB[keep], radtan_scene.p_WB[keep]
    before = track_accuracy(radtan_scene.renderer, R[:i], p[:i], out[:i])
    after = track_accuracy(radtan_scene.renderer, R[:i + 1], p[:i + 1], out[:i + 1])
    bridged = after.errors[len(before.errors):]  # the observations of the frame after the gap
    assert len(bridged) == out[i].stats.tracked and np.percentile(bridged, 95) < 2.0
    assert after.invisible == before.invisible


def test_fast_rotation_burst_keeps_tracks_with_gyro_aid(burst_scene):
    """At 3.5 rad/s the image moves ~80 px per frame: the gyro prediction keeps the tracks (measured:
    >= 123 of 150 per frame with, down to 15 without), and what is tracked stays accurate."""
    with_gyro = run(burst_scene)
    without = run(burst_scene, gyro=False)
    tracked_g = np.array([f.stats.tracked for f in with_gyro[1:]])
    tracked_n = np.array([f.stats.tracked for f in without[1:]])
    assert tracked_g.min() >= 100
    assert tracked_n.min() < 0.5 * tracked_g.min()  # the burst is hard without the gyro
    for out in (with_gyro, without):
        acc = track_accuracy(burst_scene.renderer, burst_scene.R_WB, burst_scene.p_WB, out)
        assert acc.outlier_rate(3.0) < 0.03 and acc.percentile(95) < 1.5


def test_a_vehicle_that_never_moves(static_scene):
    out = run(static_scene)
    n0 = len(out[0])
    assert n0 > 100
    for fr in out[1:]:
        s = fr.stats
        assert s.tracked == n0 and s.new == 0 and s.rejected == 0 and s.lost_klt == 0
        assert s.ransac_model == "H" and s.parallax_px < 0.5
    reasons = [fr.stats.keyframe_reason for fr in out if fr.is_keyframe]
    assert reasons[0] == "first" and set(reasons[1:]) == {"time"}
    assert len(reasons) == 1 + int((len(out) - 1) * 0.05 / FrontendConfig().kf_max_interval_s + 1e-9)


def test_bad_input_is_reported(radtan_scene):
    fe = Frontend(radtan_scene.calibration)
    t0, img = radtan_scene.frames[0]
    with pytest.raises(ValueError, match="752x480"):
        fe.process(t0, img[:100])
    with pytest.raises(ValueError, match="uint8"):
        fe.process(t0, img.astype(np.float32))
    fe.process(t0, img)
    with pytest.raises(ValueError, match="timestamps must increase"):
        fe.process(t0, img)
    with pytest.raises(ValueError, match="rotation_hint"):
        fe.process(t0 + 1, img, np.ones((3, 3)))
    with pytest.raises(ValueError, match="klt_window must be odd"):
        FrontendConfig(klt_window=20)
    with pytest.raises(ValueError, match="unknown front-end setting"):
        FrontendConfig.from_dict({"max_feature": 10})
    with pytest.raises(ValueError, match="distortion_model"):
        Frontend({"intrinsics": [1, 1, 0, 0], "distortion_model": "kb8", "distortion": [0] * 4,
                  "resolution": [10, 10]})


def test_real_euroc_standstill_frames(shared_data):
    """The 20 real V1_01 cam0 frames (the MAV standing, rotors vibrating it by < 1.2 px): every track
    survives, the homography model is chosen, and keyframes come only from time."""
    import cv2
    from previo.datasets.calibration import read_camera_yaml
    from previo.datasets.euroc import read_camera_list

    cam0 = shared_data / "euroc" / "V1_01_easy" / "mav0" / "cam0"
    cam, _, _ = read_camera_yaml(cam0 / "sensor.yaml")
    t_ns, names, _ = read_camera_list(cam0 / "data.csv")
    fe = Frontend(cam)
    out = [fe.process(int(t), cv2.imread(str(cam0 / "data" / n), cv2.IMREAD_GRAYSCALE)) for t, n in zip(t_ns, names, strict=False)]
    assert len(out) == 20 and len(out[0]) >= 100
    for fr in out[1:]:
        assert fr.stats.tracked == len(out[0]) and fr.stats.ransac_model == "H" and fr.stats.parallax_px < 2.0
    assert [fr.stats.keyframe_reason for fr in out if fr.is_keyframe] == ["first", "time"]


def test_a_featureless_view(radtan_scene):
    """A smooth gradient (not black, no corners): no tracks, no crash, keyframes only from time."""
    w, h = radtan_scene.calibration.camera.resolution
    ramp = np.tile(np.linspace(40, 200, w).astype(np.uint8), (h, 1))
    fe = Frontend(radtan_scene.calibration)
    out = [fe.process(k * 50_000_000, (ramp.astype(int) + k % 2).astype(np.uint8)) for k in range(12)]
    assert all(len(fr) == 0 and not fr.stats.flags for fr in out)
    assert [fr.stats.keyframe_reason for fr in out if fr.is_keyframe] == ["first", "time"]


def test_a_reused_image_buffer_gives_the_same_tracks(radtan_scene):
    """Drivers hand out one buffer per stream: the front-end keeps its own copy of the last good image."""
    fe = Frontend(radtan_scene.calibration)
    buf = np.empty_like(radtan_scene.frames[0][1])
    reused = []
    for (t, img), h in zip(radtan_scene.frames[:15], radtan_scene.hints()[:15], strict=False):
        buf[:] = img
        reused.append(fe.process(t, buf, h))
    normal = run(radtan_scene, frames=radtan_scene.frames[:15], hints=radtan_scene.hints()[:15])
    for a, b in zip(reused, normal, strict=False):
        assert np.array_equal(a.ids, b.ids) and np.array_equal(a.pixels, b.pixels)
