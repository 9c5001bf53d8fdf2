"""Kalibr calibration files (camchain.yaml, imu.yaml) and EuRoC sensor.yaml written by previo."""

from __future__ import annotations

import numpy as np
import pytest
from previo import ImuParams
from previo.datasets import (
    DatasetError,
    read_camchain_yaml,
    read_camera_yaml,
    read_imu_yaml,
)
from previo.datasets.calibration import write_camera_yaml, write_imu_yaml
from previo.datasets.camera import EUROC_CAM0, EUROC_T_BC
from previo.geometry.rotations import so3_exp

# TUM-VI style camchain (intrinsics and distortion of its cam0, rounded; an exact rigid T_cam_imu)
T_CAM_IMU = np.eye(4)
T_CAM_IMU[:3, :3] = so3_exp(np.array([1.2, -1.1, 1.3]))
T_CAM_IMU[:3, 3] = [0.0475, -0.0470, -0.0681]
CAMCHAIN = ("cam0:\n  T_cam_imu:\n" + "".join("  - [" + ", ".join(repr(float(x)) for x in row) + "]\n" for row in T_CAM_IMU)
            + """  camera_model: pinhole
  distortion_coeffs: [0.0034, 0.0007, -0.0021, 0.0002]
  distortion_model: equidistant
  intrinsics: [190.97, 190.97, 254.93, 256.89]
  resolution: [512, 512]
  rostopic: /cam0/image_raw
""")

IMU = """imu0:
  accelerometer_noise_density: 0.0028
  accelerometer_random_walk: 0.00086
  gyroscope_noise_density: 0.00016
  gyroscope_random_walk: 2.2e-05
  rostopic: /imu0
  update_rate: 200.0
"""


def test_camchain(tmp_path):
    p = tmp_path / "camchain.yaml"
    p.write_text(CAMCHAIN)
    cam, T_BC = read_camchain_yaml(p)
    assert cam.distortion_model == "equidistant" and cam.resolution == (512, 512)
    assert cam.intrinsics == (190.97, 190.97, 254.93, 256.89)
    np.testing.assert_allclose(T_BC @ T_CAM_IMU, np.eye(4), atol=1e-12)
    with pytest.raises(DatasetError, match="no camera 'cam1'") as e:
        read_camchain_yaml(p, "cam1")
    assert e.value.field == "cam1"
    p.write_text(CAMCHAIN.replace("equidistant", "fov"))
    with pytest.raises(DatasetError, match="not supported") as e:
        read_camchain_yaml(p)
    assert e.value.field == "cam0.distortion_model"
    p.write_text(CAMCHAIN.replace("  - [0.0, 0.0, 0.0, 1.0]\n", ""))
    assert p.read_text() != CAMCHAIN
    with pytest.raises(DatasetError, match="expected 4 rows") as e:
        read_camchain_yaml(p)
    assert e.value.field == "cam0.T_cam_imu"


def test_kalibr_imu_yaml(tmp_path):
    p = tmp_path / "imu.yaml"
    p.write_text(IMU)
    params, T, rate = read_imu_yaml(p)
    assert (params.gyro_noise_density, params.accel_noise_density, params.gyro_random_walk,
            params.accel_random_walk) == (0.00016, 0.0028, 2.2e-05, 0.00086)
    assert rate == 200.0
    np.testing.assert_array_equal(T, np.eye(4))
    p.write_text(IMU.replace("0.0028", "-1"))
    with pytest.raises(DatasetError, match=r"must be in \(0, 100\]") as e:
        read_imu_yaml(p)
    assert e.value.field == "accelerometer_noise_density"


def test_sensor_yaml_written_by_previo_reads_back_exactly(tmp_path):
    write_camera_yaml(tmp_path / "cam.yaml", EUROC_CAM0, EUROC_T_BC, 20.0)
    cam, T, rate = read_camera_yaml(tmp_path / "cam.yaml")
    assert cam == EUROC_CAM0 and rate == 20.0
    np.testing.assert_array_equal(T, EUROC_T_BC)
    params = ImuParams(1.1e-4, 2.3e-3, 4.5e-6, 6.7e-5)
    write_imu_yaml(tmp_path / "imu.yaml", params, 400.0)
    back, _, rate = read_imu_yaml(tmp_path / "imu.yaml")
    assert rate == 400.0
    assert (back.gyro_noise_density, back.accel_noise_density, back.gyro_random_walk, back.accel_random_walk) == (
        1.1e-4, 2.3e-3, 4.5e-6, 6.7e-5)
    # the OpenCV header is what EuRoC files carry, and what PyYAML alone would reject
    assert (tmp_path / "imu.yaml").read_text().startswith("%YAML:1.0\n")
