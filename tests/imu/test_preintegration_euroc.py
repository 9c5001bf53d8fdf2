"""Real data: 0.5 s IMU predictions on the full EuRoC V1_01 stream from ground-truth states and biases.

Measured here (`pytest tests/imu/test_preintegration_euroc.py -s`): with the ground-truth biases the
position error has median 6.2 mm, p95 9.7 mm; velocity 2.4 / 3.7 cm/s; rotation 0.055 / 0.124 deg. With
zero biases: 3.4 cm, 16 cm/s, 2.3 deg. The bounds below are about 1.5-2x those medians and p95s; they
catch a sign or frame error (which gives errors of decimetres to metres) and a lost bias correction."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import previo
from previo.geometry import so3_log
from previo.imu import preintegrate_interval


def prediction_errors(shared_data, use_bias):
    imu = np.loadtxt(shared_data / "euroc/V1_01_easy/mav0/imu0/data.csv", delimiter=",", comments="#")
    gt = np.loadtxt(shared_data / "groundtruth/V1_01_easy.csv", delimiter=",", comments="#")
    assert imu.shape == (29120, 7)
    params = previo.ImuParams.from_yaml(str(shared_data / "euroc/V1_01_easy/mav0/imu0/sensor.yaml"))
    t, gyro, acc = imu[:, 0].astype(np.int64), imu[:, 1:4], imu[:, 4:7]
    tg = gt[:, 0].astype(np.int64)
    R = Rotation.from_quat(gt[:, [5, 6, 7, 4]]).as_matrix()  # file has w, x, y, z
    errs = []
    for i in range(0, len(tg) - 10, 2):
        j = i + 10  # 0.5 s ahead at 20 Hz
        bg, ba = (gt[i, 11:14], gt[i, 14:17]) if use_bias else (np.zeros(3), np.zeros(3))
        pim = preintegrate_interval(params, t, acc, gyro, int(tg[i]), int(tg[j]), ba, bg)
        Rj, pj, vj = pim.predict(R[i], gt[i, 1:4], gt[i, 8:11], ba, bg)
        errs.append((np.linalg.norm(pj - gt[j, 1:4]), np.linalg.norm(vj - gt[j, 8:11]),
                     np.degrees(np.linalg.norm(so3_log(R[j].T @ Rj)))))
    return np.array(errs)


@pytest.mark.slow
def test_half_second_prediction_on_euroc_v1_01(shared_data):
    e = prediction_errors(shared_data, use_bias=True)
    med, p95 = np.median(e, axis=0), np.percentile(e, 95, axis=0)
    print(f"\nV1_01 0.5 s prediction, {len(e)} windows: position median {med[0]*1e3:.1f} mm p95 {p95[0]*1e3:.1f} mm;"
          f" velocity {med[1]*1e2:.1f}/{p95[1]*1e2:.1f} cm/s; rotation {med[2]:.3f}/{p95[2]:.3f} deg")
    assert len(e) > 1400
    assert med[0] < 0.010 and p95[0] < 0.018
    assert med[1] < 0.040 and p95[1] < 0.060
    assert med[2] < 0.10 and p95[2] < 0.20
    e0 = prediction_errors(shared_data, use_bias=False)
    assert np.median(e0[:, 2]) > 10 * med[2] and np.median(e0[:, 0]) > 3 * med[0]


def test_interval_preintegration_clips_partial_samples():
    params = previo.ImuParams(1e-4, 1e-3, 1e-5, 1e-4)
    t = np.arange(0, 11) * 5_000_000  # 200 Hz, 0 .. 50 ms
    acc = np.tile([0.0, 0.0, 9.81], (11, 1))
    gyro = np.zeros((11, 3))
    gyro[:, 2] = np.arange(11)  # a different rate per sample
    pim = preintegrate_interval(params, t, acc, gyro, 2_500_000, 12_500_000)
    assert abs(pim.delta_t - 0.010) < 1e-15
    # 2.5 ms of sample 0, 5 ms of sample 1, 2.5 ms of sample 2
    yaw = 0.0025 * 0 + 0.005 * 1 + 0.0025 * 2
    np.testing.assert_allclose(so3_log(pim.delta_R), [0, 0, yaw], atol=1e-15)
    for bad in ((-1, 10_000_000), (0, 60_000_000), (10_000_000, 10_000_000)):
        try:
            preintegrate_interval(params, t, acc, gyro, *bad)
        except ValueError:
            continue
        raise AssertionError(f"interval {bad} accepted")
