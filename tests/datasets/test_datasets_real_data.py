"""The shared real data (../shared/data) loads with the right counts and calibration values."""

from __future__ import annotations

import numpy as np
import pytest
from previo.datasets import (
    load_euroc,
    load_track_file,
    read_euroc_groundtruth,
    read_euroc_imu,
    read_tum,
    read_yaml,
)

pytestmark = pytest.mark.slow  # the whole module: see the slow marker in pyproject.toml


@pytest.fixture(scope="module")
def v101(shared_data):
    return load_euroc(shared_data / "euroc" / "V1_01_easy")


def test_euroc_v101_counts_and_calibration(v101, shared_data):
    d = v101
    assert len(d.imu) == 29120
    assert d.imu.t_ns[0] == 1403715273262142976 and d.imu.t_ns.dtype == np.int64
    assert abs(d.imu.rate_hz - 200.0) < 0.01 and abs(d.imu.duration - 145.595) < 1e-3
    assert d.imu.gaps() == []
    # first row of imu0/data.csv, gyro first
    np.testing.assert_array_equal(d.imu.gyro[0], [-0.0020943951023931952, 0.017453292519943295, 0.07749261878854824])
    np.testing.assert_array_equal(d.imu.acc[0], [9.0874956666666655, 0.13075533333333333, -3.6938381666666662])
    assert len(d.frames) == 20 and d.frames.has_images
    img = d.frames.image(0)
    assert img.shape == (480, 752) and img.dtype == np.uint8
    cal = d.calibration
    cam_yaml = read_yaml(shared_data / "euroc" / "V1_01_easy" / "mav0" / "cam0" / "sensor.yaml")
    assert cal.camera.intrinsics == tuple(cam_yaml["intrinsics"]) == (458.654, 457.296, 367.215, 248.375)
    assert cal.camera.distortion_model == "radial-tangential"
    assert cal.camera.distortion == (-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05)
    assert cal.camera.resolution == (752, 480) and cal.camera_rate_hz == 20.0
    np.testing.assert_array_equal(cal.T_BC.ravel(), cam_yaml["T_BS"]["data"])
    p = cal.imu
    assert (p.gyro_noise_density, p.accel_noise_density, p.gyro_random_walk, p.accel_random_walk) == (
        1.6968e-04, 2.0e-3, 1.9393e-05, 3.0e-3)
    assert cal.imu_rate_hz == 200.0
    assert d.ground_truth is None  # only sensor.yaml in state_groundtruth_estimate0 here


def test_groundtruth_files(shared_data):
    gt = read_euroc_groundtruth(shared_data / "groundtruth" / "V1_01_easy.csv")
    assert len(gt) == 2895 and gt.t_ns[0] == 1403715273262142976
    np.testing.assert_array_equal(gt.p[0], [0.878895, 2.1834, 0.948427])
    np.testing.assert_array_equal(gt.q[0], [0.069433, -0.824237, -0.106942, -0.551702])
    np.testing.assert_array_equal(gt.b_g[0], [-0.00224703, 0.0215352, 0.0770299])
    np.testing.assert_array_equal(gt.b_a[0], [-0.0180115, 0.0659796, 0.0309774])
    tum = read_tum(shared_data / "groundtruth" / "V1_01_easy_original.txt")
    assert len(tum) == 28712 and tum.t_ns[0] == 1403715274302140000  # exact decimal seconds -> ns
    np.testing.assert_array_equal(tum.q[0], [0.060514, -0.828459, -0.058956, -0.553641])  # qw moved first
    for name in ("V1_02_medium.csv", "MH_04_difficult.csv"):
        g = read_euroc_groundtruth(shared_data / "groundtruth" / name)
        assert len(g) > 10000 and abs(1e9 / np.median(np.diff(g.t_ns)) - 200) < 1
    imu = read_euroc_imu(shared_data / "imu" / "V1_02_medium_imu0.csv")
    assert abs(imu.rate_hz - 200) < 0.1


def test_groundtruth_interpolation(shared_data):
    gt = read_euroc_groundtruth(shared_data / "groundtruth" / "V1_01_easy.csv")
    # at the stamps: the stored values; halfway: the mean of p and the slerp midpoint of q
    at = gt.interpolate(gt.t_ns[10:20])
    np.testing.assert_allclose(at.p, gt.p[10:20], atol=1e-15)
    qn = gt.q / np.linalg.norm(gt.q, axis=1, keepdims=True)  # the file's quaternions have 6 digits
    np.testing.assert_allclose(np.abs(np.sum(at.q * qn[10:20], axis=1)), 1, atol=1e-12)
    mid = gt.interpolate((gt.t_ns[100:110] + gt.t_ns[101:111]) // 2)
    np.testing.assert_allclose(mid.p, 0.5 * (gt.p[100:110] + gt.p[101:111]), atol=1e-9)
    np.testing.assert_allclose(mid.b_a, 0.5 * (gt.b_a[100:110] + gt.b_a[101:111]), atol=1e-12)
    # the slerp midpoint is equidistant in angle from both ends
    d0 = np.abs(np.sum(mid.q * qn[100:110], axis=1))
    d1 = np.abs(np.sum(mid.q * qn[101:111], axis=1))
    np.testing.assert_allclose(d0, d1, atol=1e-9)
    with pytest.raises(ValueError, match="outside the ground truth"):
        gt.interpolate([gt.t_ns[0] - 1])


def test_eqvio_track_file(shared_data, v101):
    d = load_track_file(shared_data / "eqvio" / "V1_01_easy_first30s_tracks.csv")
    assert len(d.imu) == 6001
    tr = d.tracks
    assert tr.num_frames == 601 and tr.num_observations == 13316 and tr.num_tracks == 307
    assert np.all(np.isnan(tr.uv))  # normalized only
    # the IMU rows are EuRoC's imu0 rows; stamps from 17-digit decimal seconds agree to 1 us
    np.testing.assert_array_equal(d.imu.acc, v101.imu.acc[:6001])
    np.testing.assert_array_equal(d.imu.gyro, v101.imu.gyro[:6001])
    assert np.abs(d.imu.t_ns - v101.imu.t_ns[:6001]).max() < 1000
    # frames at 20 Hz, the first at the first IMU sample, the EuRoC camera stamps to 1 us
    assert abs(d.calibration.camera_rate_hz - 20.0) < 1e-6
    assert abs(tr.frame_t_ns[0] - v101.frames.t_ns[0]) < 1000
    # meta rows: intrinsics of cam0 and T_ci = cam0 T_BS
    assert d.calibration.camera.intrinsics == pytest.approx((458.654, 457.296, 367.215, 248.375), abs=1e-12)
    np.testing.assert_allclose(d.calibration.T_BC, v101.calibration.T_BC, atol=1e-9)
    assert d.meta["measurement_space"] == "normalized"
    np.testing.assert_array_equal(tr[0].xn[0], [0.24214458769801039, 0.29022359629266958])
