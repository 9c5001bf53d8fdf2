"""write -> read round trips are exact (bit for bit), and writing is deterministic for a seed."""

from __future__ import annotations

import dataclasses
import filecmp
import os

import numpy as np
import pytest
from previo.cli import main
from previo.datasets import (
    Frames,
    Trajectory,
    load_euroc,
    load_rosbag,
    read_tum,
    write_euroc,
    write_rosbag,
    write_tum,
)
from previo.datasets.camera import CameraModel
from previo.sim import VisionConfig, scenario, simulate


@pytest.fixture(scope="module")
def sim_data():
    return simulate(scenario("euroc-like", seed=11, duration=6.0))


def _same(a, b):
    np.testing.assert_array_equal(a, b)
    assert a.dtype == b.dtype or (a.dtype.kind == b.dtype.kind == "f")


def test_euroc_layout_round_trip_is_exact(sim_data, tmp_path):
    d = sim_data
    mav0 = write_euroc(d, tmp_path)
    for rel in ("imu0/data.csv", "imu0/sensor.yaml", "cam0/data.csv", "cam0/sensor.yaml", "body.yaml",
                "state_groundtruth_estimate0/data.csv", "tracks0/data.csv", "tracks0/landmarks.csv"):
        assert os.path.exists(os.path.join(mav0, rel)), rel
    e = load_euroc(tmp_path)
    for k in ("t_ns", "gyro", "acc"):
        _same(getattr(e.imu, k), getattr(d.imu, k))
    for k in ("t_ns", "p", "q", "v", "b_g", "b_a"):
        _same(getattr(e.ground_truth, k), getattr(d.ground_truth, k))
    _same(e.frames.t_ns, d.frames.t_ns)
    assert not e.frames.has_images
    for k in ("frame_t_ns", "frame", "track_id", "xn", "uv", "outlier", "bearing"):
        _same(getattr(e.tracks, k), getattr(d.tracks, k))
    for k in ("track_id", "point_id", "p_W"):
        _same(getattr(e.landmarks, k), getattr(d.landmarks, k))
    c, ce = d.calibration, e.calibration
    assert ce.camera == c.camera
    _same(ce.T_BC, c.T_BC)
    assert (ce.camera_rate_hz, ce.imu_rate_hz) == (c.camera_rate_hz, c.imu_rate_hz)
    for k in ("gyro_noise_density", "accel_noise_density", "gyro_random_walk", "accel_random_walk"):
        assert getattr(ce.imu, k) == getattr(c.imu, k)


def test_bearings_only_round_trip_is_exact(tmp_path):
    """Bearings-only data (Martinelli's setting): no pixels, no resolution, points behind the camera."""
    s = scenario("pure-rotation", seed=2, duration=3.0)
    s = dataclasses.replace(s, vision=VisionConfig(CameraModel((1.0, 1.0, 0.0, 0.0)), np.eye(4), max_features=3,
                                                   mean_track_length=np.inf, bearing_sigma=0.01),
                            landmarks=np.array([[3.0, 0.0, 1.4], [-3.0, 0.5, 1.0], [0.0, 3.0, 2.0]]))
    d = simulate(s)
    assert np.isnan(d.tracks.xn[:, 0]).any() and np.isfinite(d.tracks.xn[:, 0]).any()
    write_euroc(d, tmp_path)
    e = load_euroc(tmp_path)
    assert e.calibration.camera.resolution is None
    for k in ("frame_t_ns", "frame", "track_id", "xn", "uv", "outlier", "bearing"):
        _same(getattr(e.tracks, k), getattr(d.tracks, k))


def test_tum_round_trip_is_exact(sim_data, tmp_path):
    gt = sim_data.ground_truth
    path = tmp_path / "traj.txt"
    write_tum(path, gt)
    back = read_tum(path)
    for k in ("t_ns", "p", "q"):
        _same(getattr(back, k), getattr(gt, k))
    assert back.v is None
    # epoch-sized stamps keep every nanosecond (a float64 of seconds would not)
    odd = Trajectory(np.array([1403715273262142976, 1403715273262142977]), np.zeros((2, 3)), [[1, 0, 0, 0]] * 2)
    write_tum(path, odd)
    _same(read_tum(path).t_ns, odd.t_ns)


@pytest.mark.parametrize("ros1", [True, False], ids=["ros1", "ros2"])
def test_rosbag_round_trip_is_exact(sim_data, tmp_path, ros1):
    d = sim_data
    imgs = np.random.default_rng(0).integers(0, 256, (len(d.frames), 48, 64), dtype=np.uint8)
    d_img = type(d)(d.name, d.imu, d.calibration, Frames(d.frames.t_ns, loader=lambda i: imgs[i]))
    path = tmp_path / ("sim.bag" if ros1 else "sim_ros2")
    write_rosbag(d_img, path, ros1=ros1)
    e = load_rosbag(path)
    for k in ("t_ns", "gyro", "acc"):
        _same(getattr(e.imu, k), getattr(d.imu, k))
    _same(e.frames.t_ns, d.frames.t_ns)
    for i in (0, 7, len(imgs) - 1):
        _same(e.frames.image(i), imgs[i])


def test_cli_sim_is_deterministic_and_info_reads_it(tmp_path, capsys):
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    for out, seed in ((a, 3), (b, 3), (c, 4)):
        assert main(["sim", "pure-rotation", "--out", str(out), "--seed", str(seed), "--duration", "2", "--quiet"]) == 0
    files = ["imu0/data.csv", "state_groundtruth_estimate0/data.csv", "tracks0/data.csv", "cam0/sensor.yaml"]
    match, _mismatch, errors = filecmp.cmpfiles(a / "mav0", b / "mav0", files, shallow=False)
    assert match == files and not errors
    assert not filecmp.cmp(a / "mav0/imu0/data.csv", c / "mav0/imu0/data.csv", shallow=False)
    capsys.readouterr()
    assert main(["info", str(a)]) == 0
    out = capsys.readouterr().out
    assert "imu: 401 samples, 200.00 Hz, 2.000 s" in out and "cam0: 41 frames, 20.00 Hz" in out
    assert "tracks:" in out and "ground truth: 401 states" in out and "radial-tangential" in out
    assert main(["info", str(tmp_path / "missing")]) == 1
    assert "missing" in capsys.readouterr().err


def test_cli_sim_writes_a_rosbag(tmp_path, capsys):
    assert main(["sim", "constant-velocity", "--out", str(tmp_path), "--duration", "1", "--rosbag", "ros2",
                 "--quiet"]) == 0
    assert "imu_ros2" in capsys.readouterr().out
    bag = load_rosbag(tmp_path / "imu_ros2")
    _same(bag.imu.acc, load_euroc(tmp_path).imu.acc)
    assert main(["info", str(tmp_path / "imu_ros2")]) == 0
    assert "imu: 201 samples" in capsys.readouterr().out


@pytest.mark.slow
def test_cli_info_on_real_data(shared_data, capsys):
    assert main(["info", str(shared_data / "euroc" / "V1_01_easy")]) == 0
    out = capsys.readouterr().out
    assert "imu: 29120 samples, 200.00 Hz, 145.595 s" in out and "cam0: 20 frames" in out
    assert "458.654" in out and "0.0001697" in out
    assert main(["info", str(shared_data / "eqvio" / "V1_01_easy_first30s_tracks.csv")]) == 0
    assert "13316 observations of 307 tracks in 601 frames" in capsys.readouterr().out
    assert main(["info", str(shared_data / "groundtruth" / "V1_01_easy.csv")]) == 0
    assert "ground truth: 2895 states, 20.00 Hz, 144.700 s, 0 gap(s), with velocity, with biases" in capsys.readouterr().out
    assert main(["info", str(shared_data / "groundtruth" / "V1_01_easy_original.txt")]) == 0
    assert "ground truth: 28712 states, 200.00 Hz" in capsys.readouterr().out
    assert main(["info", str(shared_data / "imu" / "MH_04_difficult_imu0.csv")]) == 0
    assert "imu: 20320 samples, 200.00 Hz" in capsys.readouterr().out


def test_large_files_show_progress(sim_data, tmp_path, monkeypatch, capsys):
    from previo.datasets import csvio

    monkeypatch.setattr(csvio, "PROGRESS_BYTES", 0)  # every file counts as large
    write_euroc(sim_data, tmp_path)
    assert "writing data.csv" in capsys.readouterr().err
    load_euroc(tmp_path)
    assert "reading data.csv" in capsys.readouterr().err
