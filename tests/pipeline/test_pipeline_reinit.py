"""A re-initialization after a loss keeps the motion during the loss: the last estimate is IMU-propagated to
the new segment's first frame, its position prior inflated, and the carry recorded as an event
(docs/pipeline.md, Tracking loss). Before, the position was kept from the loss and the motion dropped."""

from __future__ import annotations

import numpy as np
import pytest

from previo.datasets import Frames, read_euroc_groundtruth
from previo.pipeline import open_dataset, run_dataset

pytestmark = pytest.mark.slow  # the whole module: see the slow marker in pyproject.toml


def test_motion_during_a_loss_is_kept(rendered_flight, tmp_path):
    run = open_dataset(rendered_flight)
    ds = run.dataset
    t0 = ds.frames.t_ns[0]
    black = {i for i, t in enumerate(ds.frames.t_ns) if 4.5 <= (t - t0) * 1e-9 < 6.0}  # 1.5 s > max_imu_only_s
    orig = ds.frames
    ds.frames = Frames(orig.t_ns, loader=lambda i: np.zeros_like(orig.image(i)) if i in black else orig.image(i))
    result, s = run_dataset(run, tmp_path)
    carried = [e for e in s["events"] if e["kind"] == "reinit_reference"]
    assert len(carried) == 1 and "IMU-propagated" in carried[0]["message"]
    last = max(f.t_ns for f in result.frames if f.segment == 0)
    first = min(f.t_ns for f in result.frames if f.segment == 1)
    traj = np.loadtxt(tmp_path / "trajectory.txt")
    stamps = np.array([f.t_ns for f in result.frames])
    moved = np.linalg.norm(traj[stamps == first, 1:4] - traj[stamps == last, 1:4])
    gt = read_euroc_groundtruth(run.groundtruth)
    true = np.linalg.norm([np.interp(first, gt.t_ns, gt.p[:, j]) - np.interp(last, gt.t_ns, gt.p[:, j])
                           for j in range(3)])
    # measured: 0.64 m estimated over the 1 s between the segments, 0.69 m true; holding the position from
    # the loss instead dropped the ~0.6 m moved after it
    assert true > 0.5 and abs(moved - true) < 0.1
