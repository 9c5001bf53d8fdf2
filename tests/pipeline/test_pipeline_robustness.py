"""Tracking loss and faults: black or frozen frames, dropped frames, an IMU gap of 0.5 s, a burst of fast rotation,
a sequence that never moves, a frame that cannot be read: no crash or hang; the run continues (IMU-only
propagation, re-initialization) or stops with a clear message, and what was estimated before is written."""

from __future__ import annotations

import json
import os
import pathlib

import numpy as np
import pytest
from conftest import position_errors
from previo.datasets import Frames, ImuData
from previo.pipeline import open_dataset, run_dataset
from previo.pipeline.runner import FrameStatus

pytestmark = pytest.mark.slow  # the whole module: see the slow marker in pyproject.toml


def _frames_with(ds, image_of):
    """The dataset's frames with image i replaced by image_of(i, original) (None keeps the original)."""
    orig = ds.frames

    def load(i):
        img = orig.image(i)
        new = image_of(i, img)
        return img if new is None else new

    return Frames(orig.t_ns, loader=load)


def _rel(ds, i) -> float:
    return (ds.frames.t_ns[i] - ds.frames.t_ns[0]) * 1e-9


def _kinds(summary) -> list[str]:
    return [e["kind"] for e in summary["events"]]


def _gt(run) -> str:
    return run.groundtruth


def test_black_frames_short_loss_is_bridged_by_the_imu(rendered_flight, tmp_path):
    run = open_dataset(rendered_flight)
    ds = run.dataset
    black = {i for i in range(len(ds.frames)) if 5.0 <= _rel(ds, i) < 5.5}  # 0.5 s < max_imu_only_s
    ds.frames = _frames_with(ds, lambda i, img: np.zeros_like(img) if i in black else None)
    result, s = run_dataset(run, tmp_path)
    assert result.stopped is None
    assert "tracking_lost" in _kinds(s) and "tracking_recovered" in _kinds(s)
    assert s["reinitializations"] == 0
    assert s["frames"]["skipped"] == len(black) and s["frames"]["posed"] == len(ds.frames)
    assert s["imu_only_frames"] >= len(black) - 1
    # 0.5 s of IMU-only propagation through the smoother's bias estimate: the trajectory stays within 5 cm.
    assert position_errors(tmp_path, _gt(run)).max() < 0.05


def test_long_black_interval_reinitializes(rendered_flight, tmp_path):
    run = open_dataset(rendered_flight)
    ds = run.dataset
    black = {i for i in range(len(ds.frames)) if 4.5 <= _rel(ds, i) < 6.0}  # 1.5 s > max_imu_only_s = 1 s
    ds.frames = _frames_with(ds, lambda i, img: np.zeros_like(img) if i in black else None)
    result, s = run_dataset(run, tmp_path)
    assert result.stopped is None
    assert "reinit_needed" in _kinds(s)
    assert [g["method"] for g in s["segments"]] == ["standstill", "re-in-motion"]  # measured: at 6.0 s
    # IMU-only poses only within the bound: none later than max_imu_only_s after the last keyframe.
    lost = [f for f in result.frames if f.status == FrameStatus.IMU_ONLY]
    assert lost and (lost[-1].t_ns - lost[0].t_ns) * 1e-9 <= 1.0 + 1e-9
    # Everything before the loss is kept in the written trajectory.
    traj = np.loadtxt(tmp_path / "trajectory.txt")
    t0 = ds.frames.t_ns[0] * 1e-9
    assert np.sum(traj[:, 0] < t0 + 4.5 - 1e-6) == sum(_rel(ds, i) < 4.5 - 1e-6 for i in range(len(ds.frames)))
    log = (tmp_path / "log.txt").read_text()
    assert "re-initializing" in log


def test_frozen_frames_are_skipped(rendered_flight, tmp_path):
    run = open_dataset(rendered_flight)
    ds = run.dataset
    frozen = [i for i in range(len(ds.frames)) if 5.0 <= _rel(ds, i) < 5.3]
    orig = ds.frames
    still = orig.image(frozen[0] - 1)  # the driver repeats the last buffer
    ds.frames = _frames_with(ds, lambda i, img: still.copy() if i in frozen else None)
    assert orig is not ds.frames
    result, s = run_dataset(run, tmp_path)
    assert result.stopped is None
    assert s["frames"]["skipped"] == len(frozen)
    assert position_errors(tmp_path, _gt(run)).max() < 0.05


def test_dropped_frames(rendered_flight, tmp_path):
    run = open_dataset(rendered_flight)
    ds = run.dataset
    keep = np.array([not (5.0 <= _rel(ds, i) < 5.8) for i in range(len(ds.frames))])  # 0.8 s: front-end reset
    ds.frames = Frames(ds.frames.t_ns[keep], [p for p, k in zip(ds.frames.paths, keep, strict=False) if k])
    result, s = run_dataset(run, tmp_path)
    assert result.stopped is None
    assert s["frames"]["processed"] == int(keep.sum()) == s["frames"]["posed"]
    assert position_errors(tmp_path, _gt(run)).max() < 0.05


def test_imu_gap_of_half_a_second(rendered_flight, tmp_path):
    run = open_dataset(rendered_flight)
    ds = run.dataset
    t = ds.imu.t_ns
    rel = (t - ds.frames.t_ns[0]) * 1e-9
    keep = ~((rel > 5.0) & (rel < 5.5))
    ds.imu = ImuData(t[keep], ds.imu.gyro[keep], ds.imu.acc[keep])
    result, s = run_dataset(run, tmp_path)
    assert result.stopped is None
    assert "imu_gap" in _kinds(s)
    assert s["frames"]["no_imu"] > 0  # frames inside the gap get no pose
    before = [f for f in result.frames if (f.t_ns - ds.frames.t_ns[0]) * 1e-9 <= 5.0]
    assert len(before) == sum(_rel(ds, i) <= 5.0 for i in range(len(ds.frames)))
    assert [g["method"] for g in s["segments"]] == ["standstill", "re-in-motion"]  # measured: re-init at 5.5 s


def test_fast_rotation_burst(rendered_burst, tmp_path):
    result, s = run_dataset(rendered_burst, tmp_path)
    assert result.stopped is None and s["frames"]["posed"] == s["frames"]["processed"]
    # gyro-aided KLT keeps the tracks through 3.6 rad/s: no loss, ATE of a few mm (measured 0.19 cm)
    assert position_errors(tmp_path, s["groundtruth"]).max() < 0.03


def test_sequence_that_never_moves(rendered_still, tmp_path):
    result, s = run_dataset(rendered_still, tmp_path)
    assert result.stopped is None
    assert s["segments"][0]["method"] == "standstill"
    assert s["frames"]["posed"] == s["frames"]["processed"]
    traj = np.loadtxt(tmp_path / "trajectory.txt")
    # no motion, no parallax: the IMU and the zero-velocity start hold the position (drift below 2 cm)
    assert np.linalg.norm(traj[:, 1:4] - traj[0, 1:4], axis=1).max() < 0.02


def test_unreadable_frame_stops_and_keeps_the_estimates(rendered_flight, tmp_path):
    run = open_dataset(rendered_flight)
    ds = run.dataset
    bad = int(np.searchsorted(ds.frames.t_ns, ds.frames.t_ns[0] + 5_500_000_000))

    def corrupt(i, img):
        if i == bad:
            raise OSError(f"cannot read frame {i}: simulated I/O error")

    ds.frames = _frames_with(ds, corrupt)
    result, _ = run_dataset(run, tmp_path)
    assert result.stopped is not None and "simulated I/O error" in result.stopped
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "stopped" and "simulated I/O error" in info["stopped"]
    assert len(np.loadtxt(tmp_path / "trajectory.txt")) == bad
    assert os.path.exists(tmp_path / "states.csv")


def test_truncated_png_stops_naming_the_file_and_keeps_the_estimates(rendered_flight, tmp_path):
    run = open_dataset(rendered_flight)
    ds = run.dataset
    bad = int(np.searchsorted(ds.frames.t_ns, ds.frames.t_ns[0] + 5_500_000_000))
    paths = list(ds.frames.paths)
    cut = tmp_path / "cut.png"
    data = pathlib.Path(paths[bad]).read_bytes()
    cut.write_bytes(data[: len(data) // 3])  # a copy cut off mid-file, as by a full disk
    paths[bad] = str(cut)
    ds.frames = Frames(ds.frames.t_ns, paths)
    out = tmp_path / "out"
    result, _ = run_dataset(run, out)
    assert result.stopped is not None
    assert f"{cut}: image of frame {bad} could not be decoded: truncated" in result.stopped
    assert len(np.loadtxt(out / "trajectory.txt")) == bad


def test_a_run_records_its_cpu_time_and_restores_opencv_threads(rendered_still, tmp_path):
    """The image source runs OpenCV on one thread and restores the caller's setting afterwards; run.json
    carries the loop's CPU time and the real-time factor from it (sensor s / CPU s)."""
    import cv2

    before = cv2.getNumThreads()
    cv2.setNumThreads(2)
    try:
        result, s = run_dataset(rendered_still, tmp_path)
        assert cv2.getNumThreads() == 2
    finally:
        cv2.setNumThreads(before)
    assert result.stopped is None and s["cpu_s"] > 0
    assert s["timing"]["realtime_factor_cpu"] == s["data_s"] / s["cpu_s"]
