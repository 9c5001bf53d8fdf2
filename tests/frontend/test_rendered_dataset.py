"""End to end through the files: a rendered EuRoC-layout recording (scenario `euroc-like`, IMU with noise
and biases, ground truth) read back by load_euroc and tracked with gyro hints from its own IMU; the tracks
agree with the rendered truth and convert to previo.datasets.Tracks."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from previo.datasets.euroc import load_euroc
from previo.geometry.rotations import quat_to_rot
from previo.datasets.tracks import read_tracks, write_tracks
from previo.frontend.run import track_dataset
from previo.sim.render import Renderer, Room, RoomTexture
from previo.sim.render_dataset import write_rendered_euroc
from previo.sim.render_truth import track_accuracy
from previo.sim.scenarios import scenario


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    s = scenario("euroc-like", seed=4, duration=2.0)
    out = tmp_path_factory.mktemp("rendered")
    write_rendered_euroc(s, out)
    return s, load_euroc(out)


@pytest.mark.slow
def test_tracking_a_rendered_recording(rendered, tmp_path):
    s, ds = rendered
    assert len(ds.frames) == 41 and ds.frames.has_images and ds.calibration is not None
    tracks, stats = track_dataset(ds)
    assert tracks.num_observations == sum(st.total for st in stats)
    assert all(st.total > 100 for st in stats)
    # Ground-truth poses at the frame stamps (the camera stamps are on the 200 Hz ground-truth grid).
    gt = ds.ground_truth
    idx = np.searchsorted(gt.t_ns, ds.frames.t_ns)
    assert np.array_equal(gt.t_ns[idx], ds.frames.t_ns)
    R, p = quat_to_rot(gt.q[idx]), gt.p[idx]
    renderer = Renderer(ds.calibration, texture=RoomTexture(Room(), seed=s.seed))
    frames = [_frame(tracks, i, st) for i, st in enumerate(stats)]
    acc = track_accuracy(renderer, R, p, frames)
    assert acc.median_error(max_age=2) < 0.15 and acc.percentile(95) < 2.5 and acc.outlier_rate() < 0.015
    write_tracks(tmp_path / "tracks.csv", tracks)
    back = read_tracks(tmp_path / "tracks.csv", ds.frames.t_ns)
    assert np.array_equal(back.track_id, tracks.track_id)
    np.testing.assert_allclose(back.xn, tracks.xn, rtol=0, atol=1e-12)


def _frame(tracks, i, stats):
    """A FrameTracks-like view of frame i of a Tracks object (ids, pixels, track lengths so far)."""
    from previo.frontend import FrameTracks

    m = tracks.frame == i
    ids = tracks.track_id[m]
    first_seen = {}
    for f, t in zip(tracks.frame, tracks.track_id, strict=False):
        first_seen.setdefault(int(t), int(f))
    lengths = np.array([i - first_seen[int(t)] + 1 for t in ids])  # tracks are continuous
    return FrameTracks(int(tracks.frame_t_ns[i]), ids, tracks.xn[m], tracks.uv[m], lengths, stats)


def test_an_imu_gap_withholds_the_rotation_hint(rendered):
    """0.5 s without IMU samples: the frames inside get no gyro hint (not a held sample), tracking goes on."""
    from previo.datasets.imu import ImuData
    from previo.frontend.run import imu_covers, track_frames

    _, ds = rendered
    t = ds.imu.t_ns
    gap = (t > t[0] + 500_000_000) & (t < t[0] + 1_000_000_000)
    imu = ImuData(t[~gap], ds.imu.gyro[~gap], ds.imu.acc[~gap])
    f = ds.frames.t_ns
    covered = [imu_covers(imu, int(a), int(b)) for a, b in itertools.pairwise(f)]
    inside = (f[1:] > t[0] + 500_000_000) & (f[:-1] < t[0] + 1_000_000_000)
    assert not any(np.array(covered)[inside]) and all(np.array(covered)[~inside])
    out = list(track_frames(ds.frames, ds.calibration, imu))
    assert len(out) == len(f) and min(o.stats.tracked for o in out[1:]) > 100
