"""Robust closed form (docs/martinelli.md section 8): bearing-angle refinement with a chi-square outlier
gate and the sanity check that demotes a collapsed solution, on the simulated EuRoC-like flight (1 px
noise, 2% gross outliers) started in motion at 2 s."""

import dataclasses

import numpy as np
import pytest
from previo.geometry.rotations import quat_to_rot
from previo.init import InitStatus, camera_transform, initialize_in_motion, window_from_measurements
from previo.init.robust import refine_bearings
from previo.sim import scenario, simulate

START_S = 2.0
SEEDS = (0, 1, 2, 3, 5)


def _flight(seed, outliers=True, noise=True, acc_bias=True):
    s = scenario("euroc-like", seed, 3.5)
    if not acc_bias:
        s = dataclasses.replace(s, bias_acc0=np.zeros(3))
    if not outliers:
        s = dataclasses.replace(s, vision=dataclasses.replace(s.vision, outlier_fraction=0.0))
    return simulate(s, imu_noise=noise, camera_noise=noise)


def _init(d, frames=(20, 20), **kw):  # 20 frames at 20 Hz: 0.95 s of data
    return initialize_in_motion(d.imu, d.tracks, d.calibration, t_start_ns=int(d.imu.t_ns[0] + START_S * 1e9),
                                min_frames=frames[0], max_frames=frames[1], imu_params=d.calibration.imu, **kw)


def _errors(d, r):
    """(gravity direction error [deg], velocity error [m/s]) against the truth at the window's first frame."""
    k = int(np.searchsorted(d.ground_truth.t_ns, r.t_ns))
    R1 = quat_to_rot(d.ground_truth.q[k])
    G, V = R1.T @ [0.0, 0.0, -9.81], R1.T @ d.ground_truth.v[k]
    return float(np.degrees(np.arccos(np.clip(r.gravity @ G / (9.81 * np.linalg.norm(r.gravity)), -1, 1)))), \
        float(np.linalg.norm(r.velocity - V))


@pytest.fixture(scope="module")
def results():
    out = {}
    for seed in SEEDS:
        d, clean = _flight(seed), _flight(seed, outliers=False)
        out[seed] = (_errors(d, _init(d)), _errors(clean, _init(clean)), _errors(d, _init(d, bearing_check=False)))
    return out


@pytest.mark.slow
def test_outliers_no_longer_break_the_gravity_estimate(results):
    """20 frames (0.95 s) from 2 s. Measured over seeds 0, 1, 2, 3, 5: gravity error with 2% outliers
    0.52 / 0.93 / 0.45 / 0.51 / 0.13 deg, without outliers 0.51 / 0.52 / 0.46 / 0.40 / 0.15 deg; velocity error
    0.03-0.13 m/s; the plain closed form on the outlier data 0.2-6.0 deg and 0.68-1.25 m/s (collapsed: about
    the true speed). Bounds: 1.5 deg and 0.3 m/s per seed, within 0.6 deg of the no-outlier value; the plain
    closed form worse on average by 3x in gravity and 5x in velocity."""
    for seed, ((g_out, v_out), (g_clean, _), _) in results.items():
        print(f"seed {seed}: gravity error {g_out:.2f} deg with outliers, {g_clean:.2f} deg without, v {v_out:.3f} m/s; "
              f"plain closed form {results[seed][2][0]:.2f} deg, v {results[seed][2][1]:.3f} m/s")
        assert g_out < 1.5 and g_out < g_clean + 0.6
        assert v_out < 0.3
    robust, plain = (np.mean([r[i] for r in results.values()], axis=0) for i in (0, 2))
    print(f"mean errors: robust {robust[0]:.2f} deg, {robust[1]:.3f} m/s; plain {plain[0]:.2f} deg, {plain[1]:.3f} m/s")
    assert plain[0] > 3 * robust[0] and plain[1] > 5 * robust[1]


def test_gate_finds_corrupted_features_on_exact_data():
    """Exact IMU (constant gyro bias, no accelerometer bias: the refinement does not estimate it) and exact
    bearings except three features corrupted in one frame: the gate drops exactly those, and the
    refinement from a perturbed start recovers G, V and the gyro bias."""
    d = _flight(0, noise=False, acc_bias=False)
    ft = d.tracks.frame_t_ns
    st = int(np.searchsorted(ft, d.imu.t_ns[0] + START_S * 1e9))
    obs = [d.tracks[st + j] for j in range(20)]
    ids = obs[0].ids
    for o in obs[1:]:
        ids = np.intersect1d(ids, o.ids)
    B = np.stack([o.bearings[np.searchsorted(o.ids, ids)] for o in obs])
    bad = [3, 17, 40]
    B[4, bad] = B[4, bad][:, [1, 2, 0]]  # gross outliers: permuted bearing components in frame 5
    B[4, bad] /= np.linalg.norm(B[4, bad], axis=1, keepdims=True)
    k = int(np.searchsorted(d.ground_truth.t_ns, ft[st]))
    R1 = quat_to_rot(d.ground_truth.q[k])
    G, V = R1.T @ [0.0, 0.0, -9.81], R1.T @ d.ground_truth.v[k]
    R_BC, t_BC = camera_transform(d.calibration)
    fit = refine_bearings(lambda bg: window_from_measurements(d.imu, ft[st:st + 20], B, 9.81, None, bg), B,
                          G + [0.2, -0.1, 0.0], V + 0.1, np.zeros(3), R_BC, t_BC, 1.0 / 458.0)
    assert sorted(np.nonzero(~fit.inliers)[0].tolist()) == bad
    assert np.degrees(np.arccos(np.clip(fit.G @ G / 9.81**2, -1, 1))) < 1e-3
    assert np.abs(fit.V - V).max() < 1e-4 and np.abs(fit.bias_gyro - d.ground_truth.b_g[k]).max() < 1e-5
    assert fit.rms_inliers < 1e-6


@pytest.mark.slow
def test_sanity_check_demotes_to_insufficient_with_the_reason():
    d = _flight(1)
    r = _init(d, (10, 11), max_speed=0.05)
    assert r.status is InitStatus.INSUFFICIENT and "|V|" in r.reason and r.state is None
    r = _init(d, (10, 11), bearing_sigma=1e-6)  # 0.0005 px: no solution has a bearing RMS consistent with it
    assert r.status is InitStatus.INSUFFICIENT and "bearing" in r.reason
