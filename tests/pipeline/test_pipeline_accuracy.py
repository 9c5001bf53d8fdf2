"""End-to-end accuracy and behaviour: simulated tracks (several trajectories and seeds), rendered images,
the real V1_01 tracks and images through `previo run`; camera-rate poses, determinism, the log."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from previo.cli import main
from previo.eval import ate, load_trajectory
from previo.pipeline import (
    Pipeline,
    run_dataset,
    smoothed_states,
    track_source,
)
from previo.pipeline.output import _gt
from previo.sim import scenario, simulate

# In the real data (tests/conftest.py: the shared_data fixture fails when it is missing).
TRACKS = "eqvio/V1_01_easy_first30s_tracks.csv"
GT = "groundtruth/V1_01_easy.csv"


def _sim_run(name, seed, duration, keyframe_every=4, config=None):
    ds = simulate(scenario(name, seed, duration))
    p = Pipeline(ds.imu, ds.calibration, ds.calibration.imu, config)
    r = p.run(track_source(ds.tracks, keyframe_every))
    est = _gt([f.t_ns for f in r.frames], smoothed_states(r, p.imu, ds.calibration.imu))
    return ds, r, est


@pytest.mark.slow
@pytest.mark.parametrize("name, seed, duration, bound_cm", [
    ("standstill-start", 0, 15.0, 2.0),   # measured 0.45 cm
    ("standstill-start", 3, 15.0, 3.0),   # measured 0.36 cm
    ("euroc-like", 0, 15.0, 2.0),         # in-motion start (refined window); measured 0.65 cm
    ("euroc-like", 2, 15.0, 2.0),         # in-motion start; measured 0.44 cm
])
def test_simulated_tracks_ate(name, seed, duration, bound_cm):
    ds, r, est = _sim_run(name, seed, duration)
    assert r.stopped is None and r.counts["posed"] == r.counts["processed"] - r.counts["uninitialized"]
    assert r.segments[0].method == ("standstill" if name == "standstill-start" else "in-motion")
    a = ate(est, ds.ground_truth)
    assert a.rmse * 100 < bound_cm, a.summary()


def test_camera_rate_poses_between_keyframes_are_imu_propagated():
    ds, r, est = _sim_run("standstill-start", 0, 8.0, keyframe_every=4)
    kf = np.array([f.keyframe for f in r.frames])
    assert kf.sum() * 4 >= len(kf) >= kf.sum() * 4 - 3 and len(r.frames) == ds.tracks.num_frames
    a = ate(est, ds.ground_truth)
    # the propagated frames are as good as the keyframes: 0.2 s of IMU at the smoothed bias
    err = a.errors
    assert np.median(err[~kf]) < 2 * np.median(err[kf]) + 1e-3 and a.rmse < 0.02


def test_simulated_runs_are_deterministic():
    _, _, a = _sim_run("standstill-start", 0, 6.0)
    _, _, b = _sim_run("standstill-start", 0, 6.0)
    assert np.array_equal(a.p, b.p) and np.array_equal(a.q, b.q)


@pytest.mark.slow
def test_rendered_runs_are_deterministic(rendered_still, tmp_path):
    run_dataset(rendered_still, tmp_path / "a")
    run_dataset(rendered_still, tmp_path / "b")
    assert (tmp_path / "a" / "trajectory.txt").read_bytes() == (tmp_path / "b" / "trajectory.txt").read_bytes()


@pytest.mark.slow
def test_rendered_images_ate_and_run_directory(rendered_flight, tmp_path):
    _, s = run_dataset(rendered_flight, tmp_path)
    for name in ("trajectory.txt", "trajectory_causal.txt", "keyframes.txt", "states.csv", "frames.csv", "timing.csv",
                 "config.yaml", "log.txt", "run.json"):
        assert os.path.exists(tmp_path / name), name
    assert s["input"] == "images" and s["groundtruth"].endswith("state_groundtruth_estimate0/data.csv")
    a = ate(load_trajectory(tmp_path / "trajectory.txt"), load_trajectory(s["groundtruth"]))
    assert a.rmse < 0.02, a.summary()  # measured 0.3 cm
    header = (tmp_path / "timing.csv").read_text().splitlines()[0]
    assert header == "t_ns,load_ms,frontend_ms,backend_ms,total_ms"
    assert s["timing"]["frontend_ms_per_frame"] > 0 and s["timing"]["backend_ms_per_keyframe"] > 0


@pytest.mark.slow
def test_real_v101_tracks_through_the_command_line(tmp_path, capsys, shared_data):
    out, tracks, gt = tmp_path / "v101", str(shared_data / TRACKS), str(shared_data / GT)
    assert main(["run", tracks, "--out", str(out), "--groundtruth", gt, "--timing"]) == 0
    printed = capsys.readouterr().out
    assert "imu noise: EuRoC ADIS16448 defaults" in printed and "front-end / frame" in printed
    assert "EuRoC ADIS16448 defaults" in (out / "log.txt").read_text()
    assert main(["eval", str(out / "trajectory.txt"), gt, "--window", "5.6", "30", "--json", str(tmp_path / "e.json")]) == 0
    rmse = json.loads((tmp_path / "e.json").read_text())["ate"]["rmse"]
    # measured 1.04 cm with the defaults (window 20, every 6th frame a keyframe, 0.5 px); OpenVINS 1.27 cm
    assert rmse < 0.0127
    info = json.loads((out / "run.json").read_text())
    assert info["frames"]["posed"] == 601 and info["segments"][0]["method"] == "standstill"


@pytest.mark.slow
def test_real_tracks_with_imu_yaml_says_so(tmp_path, shared_data):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("input:\n  end_s: 1.0\n")
    imu_yaml = str(shared_data / "euroc/V1_01_easy/mav0/imu0/sensor.yaml")
    _, s = run_dataset(str(shared_data / TRACKS), tmp_path / "o", str(cfg), imu_yaml=imu_yaml)
    assert s["imu_noise"] == f"--imu-yaml {imu_yaml}" and s["frames"]["processed"] == 21


@pytest.mark.slow
def test_real_euroc_images(tmp_path, shared_data):
    """The 20 real V1_01 images (the MAV standing): standstill start, every frame posed, no drift."""
    _, s = run_dataset(str(shared_data / "euroc/V1_01_easy"), tmp_path)
    assert s["input"] == "images" and s["frames"]["posed"] == 20
    assert s["segments"][0]["method"] == "standstill"
    traj = np.loadtxt(tmp_path / "trajectory.txt")
    assert np.linalg.norm(traj[:, 1:4] - traj[0, 1:4], axis=1).max() < 0.02


def test_missing_dataset_and_bad_kind(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope"), "--out", str(tmp_path / "o")]) == 1
    assert "nope not found" in capsys.readouterr().err
    f = tmp_path / "x.csv"
    f.write_text("a,b\n1,2\n")
    assert main(["run", str(f), "--out", str(tmp_path / "o")]) == 1
    assert "not an EuRoC folder" in capsys.readouterr().err


@pytest.mark.slow
def test_ros_bag_input(rendered_still, tmp_path, capsys):
    """ROS 1 and ROS 2 bags of the rendered still sequence: refused without --calib (bags carry none), then
    run; the two containers give the same trajectory, byte for byte (deterministic runs)."""
    from previo.datasets import load_euroc, write_rosbag

    calib = os.path.join(rendered_still, "cam0", "sensor.yaml")
    trajectories = []
    for ros1, name in ((True, "still.bag"), (False, "still_ros2")):
        bag, out = tmp_path / name, tmp_path / f"o_{name}"
        write_rosbag(load_euroc(rendered_still), bag, ros1=ros1)
        assert main(["run", str(bag), "--out", str(out)]) == 1
        assert "give --calib" in capsys.readouterr().err
        assert main(["run", str(bag), "--out", str(out), "--calib", calib, "--quiet"]) == 0
        info = json.loads((out / "run.json").read_text())
        assert info["kind"] == "rosbag" and info["input"] == "images"
        assert info["frames"]["posed"] == info["frames"]["processed"]
        assert info["imu_noise"].startswith("EuRoC ADIS16448 defaults")
        trajectories.append((out / "trajectory.txt").read_text())
    assert len(trajectories[0].splitlines()) > 50 and trajectories[0] == trajectories[1]


@pytest.mark.parametrize("name, method", [("euroc-like", "in-motion"), ("standstill-start", "standstill")])
def test_only_in_motion_starts_use_the_initial_span(name, method):
    """init.in_motion_span_s reaches the smoother (FixedLagOptions.initial_span_s, whose behaviour
    tests/backend/test_fixed_lag.py checks) after an in-motion start; a standstill start uses none."""
    from previo.pipeline import PipelineConfig

    cfg = PipelineConfig()
    cfg.init.in_motion_span_s = 3.5
    ds = simulate(scenario(name, 0, 5.0))
    p = Pipeline(ds.imu, ds.calibration, ds.calibration.imu, cfg)
    r = p.run(track_source(ds.tracks, 4))
    assert [g.method for g in r.segments] == [method]
    assert p.options.initial_span_s == (3.5 if method == "in-motion" else 0.0)


@pytest.mark.slow
def test_rendered_images_with_reobservation_get_the_pipeline_pose(rendered_flight, tmp_path, monkeypatch):
    """frontend.reobserve: from the initialization on the front-end gets the IMU-propagated pose of every
    frame (none before), and the run stays as accurate."""
    from previo.frontend import Frontend, FrontendConfig
    from previo.pipeline import PipelineConfig

    seen = []
    process = Frontend.process

    def spy(self, t_ns, image, rotation_hint=None, image_right=None, pose=None):
        out = process(self, t_ns, image, rotation_hint, image_right, pose)
        seen.append((pose is not None, out.stats.map_points))
        return out

    monkeypatch.setattr(Frontend, "process", spy)
    cfg = PipelineConfig()
    cfg.frontend = FrontendConfig(reobserve=True)
    _, s = run_dataset(rendered_flight, tmp_path, cfg)
    posed = np.array([p for p, _ in seen])
    assert not posed[0] and posed[-1] and np.all(np.diff(posed.astype(int)) >= 0)  # none until initialized
    assert seen[-1][1] > 50  # the map filled from the pipeline's poses
    a = ate(load_trajectory(tmp_path / "trajectory.txt"), load_trajectory(s["groundtruth"]))
    assert a.rmse < 0.02, a.summary()
