"""Real data: EuRoC V1_01_easy, the first 30 s as feature tracks (../shared/data/eqvio) with the
V1_01 imu0 noise, standstill initialization and the fixed-lag smoother; ATE of the keyframe positions
against the ground truth after SE(3) alignment over 5.6-30 s after the first frame (the flying part),
beside OpenVINS's published trajectory evaluated the same way (1.27 cm)."""

from __future__ import annotations

import numpy as np
import pytest

from previo import ImuParams
from previo.backend import Vio
from previo.init import standstill_init
from previo.datasets import load_track_file, read_euroc_groundtruth
from previo.eval.metrics import ate, load_trajectory

pytestmark = pytest.mark.slow  # the whole module: see the slow marker in pyproject.toml

WINDOW = (5.6, 30.0)


@pytest.fixture(scope="module")
def v101(shared_data):
    d = load_track_file(shared_data / "eqvio" / "V1_01_easy_first30s_tracks.csv")
    params = ImuParams.from_yaml(str(shared_data / "euroc" / "V1_01_easy" / "mav0" / "imu0" / "sensor.yaml"))
    gt = read_euroc_groundtruth(shared_data / "groundtruth" / "V1_01_easy.csv")
    return d, params, gt


def test_standstill_init_on_v101(v101):
    d, _, gt = v101
    init = standstill_init(d.imu.t_ns, d.imu.acc, d.imu.gyro)
    t_still = (init.t_end_ns - d.imu.t_ns[0]) * 1e-9
    assert 4.0 < t_still < 5.3  # the MAV stands still for ~5.2 s
    # Gyro bias vs the dataset's own estimate (not truth: the README says so), and gravity direction vs
    # the ground-truth attitude at the first frame.
    assert np.linalg.norm(init.state.bias_gyro - gt.b_g[0]) < 2e-3
    from previo.geometry.rotations import quat_to_rot

    up_true = quat_to_rot(gt.q[0]).T @ [0, 0, 1]
    up_est = init.state.R.T @ [0, 0, 1]
    assert np.degrees(np.arccos(np.clip(up_true @ up_est, -1, 1))) < 1.0


def test_fixed_lag_ate_on_v101(v101, shared_data):
    d, params, gt = v101
    cal = d.calibration
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = cal.R_BC, cal.t_BC
    init = standstill_init(d.imu.t_ns, d.imu.acc, d.imu.gyro)
    # Every 6th frame a keyframe (3.3 Hz), window 20 (6 s), 0.5 px: measured 1.04 cm. The time span of the
    # window is what matters (docs/backend.md, "Measured": every 2nd frame 2.24 cm, every 5th 1.20 cm).
    vio = Vio(params, T, pixel_sigma=0.5, focal=cal.camera.intrinsics[0], window=20, keyframe_every=6)
    res = vio.run(d.imu.t_ns, d.imu.acc, d.imu.gyro, d.tracks, init.state, init.covariance)
    ours = ate(res.trajectory(), gt, align="se3", window=WINDOW).rmse
    ov = ate(load_trajectory(shared_data / "peers" / "openvins_V1_01_easy.txt"), gt, align="se3", window=WINDOW).rmse
    print(f"V1_01 5.6-30 s ATE: previo fixed-lag {ours * 100:.2f} cm, OpenVINS {ov * 100:.2f} cm; "
          f"update median {np.median(res.update_time_s) * 1e3:.1f} ms")
    assert res.resets == 0
    assert ov == pytest.approx(0.0127, abs=0.001)
    assert ours < ov  # the goal: at or below OpenVINS on the same window
