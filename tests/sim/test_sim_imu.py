"""IMU synthesis: exact for PreintegratedImu's zero-order hold (Forster eq. 24) without noise, and noise
exactly as ImuParams defines it (discrete sigmas, Allan deviation slopes and levels)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from previo import ImuParams, PreintegratedImu
from previo.sim import (
    PiecewiseTrajectory,
    scenario,
    simulate,
    synthesize_imu,
    truth_trajectory,
)

G = np.array([0.0, 0.0, -9.81])


@pytest.fixture(scope="module")
def clean60():
    s = scenario("euroc-like", seed=0, duration=60.0)
    s = dataclasses.replace(s, bias_acc0=np.array([0.02, -0.03, 0.05]), bias_gyro0=np.array([0.01, 0.002, -0.004]))
    truth = truth_trajectory(s)
    sim = synthesize_imu(truth, s.imu_stamps, s.imu_params, None, s.bias_acc0, s.bias_gyro0, noise=False)
    return s, truth, sim, np.diff(s.imu_stamps) * 1e-9


def _chain(s, truth, sim, dt, window):
    """Dead-reckon from the true initial state with one PreintegratedImu per window of samples; max error."""
    R, p, v = truth.R[0], truth.p[0], truth.v[0]
    n = len(sim.imu)
    err = 0.0
    for k0 in range(0, n, window):
        k1 = min(n, k0 + window)
        pim = PreintegratedImu(s.imu_params, s.bias_acc0, s.bias_gyro0)
        pim.integrate_batch(sim.imu.acc[k0:k1], sim.imu.gyro[k0:k1], dt[k0:k1])
        R, p, v = pim.predict(R, p, v, s.bias_acc0, s.bias_gyro0)
        err = max(err, np.abs(R - truth.R[k1]).max(), np.abs(p - truth.p[k1]).max(), np.abs(v - truth.v[k1]).max())
    return err


@pytest.mark.parametrize("window", [1, 20, 200])
def test_noise_free_samples_reproduce_truth_to_1e9_over_60s(clean60, window):
    s, truth, sim, dt = clean60
    assert len(sim.imu) == 12001
    # one sample, 0.1 s and 1 s preintegration windows chained over 60 s: the 1e-9
    assert _chain(s, truth, sim, dt, window) < 1e-9


def test_one_60s_window_is_exact_up_to_rounding(clean60):
    s, truth, sim, dt = clean60
    pim = PreintegratedImu(s.imu_params, s.bias_acc0, s.bias_gyro0)
    pim.integrate_batch(sim.imu.acc, sim.imu.gyro, dt[: len(sim.imu)])
    R, p, v = pim.predict(truth.R[0], truth.p[0], truth.v[0], s.bias_acc0, s.bias_gyro0)
    n = len(sim.imu)
    assert np.abs(R - truth.R[n]).max() < 1e-12 and np.abs(v - truth.v[n]).max() < 1e-9
    # p_j = p_i + v_i T + g T^2/2 + R_i Delta p cancels two terms of 1/2 g T^2 = 17.7 km: rounding of
    # ~1e-16 relative on 12000 summands leaves ~1e-8 m (4e-13 relative)
    assert np.abs(p - truth.p[n]).max() < 3e-8


def test_instantaneous_samples_would_not_be_exact(clean60):
    """Sampling a(t_k), omega(t_k) of the smooth trajectory instead of the held values drifts far beyond
    1e-9: the derived held samples are what makes the test above meaningful."""
    s, truth, _sim, dt = clean60
    st = s.trajectory.evaluate((s.imu_stamps[:-1] - s.t0_ns) * 1e-9)
    acc = np.einsum("kji,kj->ki", st.R, st.a - G) + s.bias_acc0
    gyro = st.omega + s.bias_gyro0
    pim = PreintegratedImu(s.imu_params, s.bias_acc0, s.bias_gyro0)
    pim.integrate_batch(acc[:200], gyro[:200], dt[:200])
    _, p, _ = pim.predict(truth.R[0], truth.p[0], truth.v[0], s.bias_acc0, s.bias_gyro0)
    assert np.abs(p - truth.p[200]).max() > 1e-5


def _static(n, dt_s):
    z = np.zeros((n + 1, 3))
    return PiecewiseTrajectory(np.arange(n + 1) * dt_s, np.broadcast_to(np.eye(3), (n + 1, 3, 3)), z, z, z[:-1], z[:-1])


def _allan(x, dt, taus):
    """Overlapping Allan deviation of rate samples x (N,) at averaging times taus [s]."""
    theta = np.concatenate([[0.0], np.cumsum(x) * dt])
    out = []
    for tau in taus:
        m = round(tau / dt)
        d = theta[2 * m:] - 2 * theta[m:-m] + theta[: -2 * m]
        out.append(np.sqrt(np.mean(d * d) / (2 * (m * dt) ** 2)))
    return np.array(out)


def test_white_noise_level_and_allan_slope():
    rate = 200.0
    n = 400_000  # 2000 s
    traj = _static(n, 1 / rate)
    t_ns = np.arange(n + 1, dtype=np.int64) * 5_000_000
    params = ImuParams(1.7e-4, 2.0e-3, 0.0, 0.0)
    sim = synthesize_imu(traj, t_ns, params, np.random.default_rng(7))
    gyro, acc = sim.imu.gyro, sim.imu.acc - [0, 0, 9.81]
    # discrete sigma = sigma_c / sqrt(dt); 400k samples: the std is known to 0.1%, tolerance 1%
    np.testing.assert_allclose(gyro.std(axis=0), 1.7e-4 * np.sqrt(rate), rtol=1e-2)
    np.testing.assert_allclose(acc.std(axis=0), 2.0e-3 * np.sqrt(rate), rtol=1e-2)
    taus = np.array([0.1, 1.0, 10.0])
    for x, density in ((gyro, 1.7e-4), (acc, 2.0e-3)):
        ad = np.mean([_allan(x[:, j], 1 / rate, taus) for j in range(3)], axis=0)
        # white noise: sigma_A(tau) = N / sqrt(tau); level at tau = 1 s within 5% (3 axes of 2000 s:
        # ~1% statistical), slope over two decades -1/2 within 0.03
        np.testing.assert_allclose(ad[1], density, rtol=0.05)
        slope = np.polyfit(np.log10(taus), np.log10(ad), 1)[0]
        assert abs(slope + 0.5) < 0.03, slope


def test_bias_random_walk_level_and_allan_slope():
    rate = 10.0
    n = 200_000  # 20000 s at 10 Hz
    traj = _static(n, 1 / rate)
    t_ns = np.arange(n + 1, dtype=np.int64) * 100_000_000
    params = ImuParams(0.0, 0.0, 2.0e-5, 3.0e-3)
    sim = synthesize_imu(traj, t_ns, params, np.random.default_rng(8))
    # bias step sigma = sigma_c sqrt(dt), within 1% (200k steps)
    np.testing.assert_allclose(np.diff(sim.bias_gyro, axis=0).std(axis=0), 2.0e-5 * np.sqrt(0.1), rtol=1e-2)
    np.testing.assert_allclose(np.diff(sim.bias_acc, axis=0).std(axis=0), 3.0e-3 * np.sqrt(0.1), rtol=1e-2)
    np.testing.assert_array_equal(sim.imu.gyro, sim.bias_gyro)  # no white noise configured
    taus = np.array([10.0, 30.0, 100.0])
    for x, K in ((sim.imu.gyro, 2.0e-5), (sim.imu.acc - [0, 0, 9.81], 3.0e-3)):
        ad = np.mean([_allan(x[:, j], 1 / rate, taus) for j in range(3)], axis=0)
        # rate random walk: sigma_A(tau) = K sqrt(tau / 3); at tau = 100 s from 20000 s and 3 axes the
        # estimate scatters by ~5%: level within 15%, slope +1/2 within 0.1
        np.testing.assert_allclose(ad, K * np.sqrt(taus / 3), rtol=0.15)
        slope = np.polyfit(np.log10(taus), np.log10(ad), 1)[0]
        assert abs(slope - 0.5) < 0.1, slope


def test_simulate_noise_is_the_configured_noise_and_is_deterministic():
    s = scenario("figure-eight", seed=4, duration=20.0)
    noisy = simulate(s, camera_noise=False)
    clean = simulate(s, imu_noise=False, camera_noise=False)
    gt = noisy.ground_truth
    # measured = exact + walking bias + white noise, so removing exact and bias leaves white noise
    eta_g = noisy.imu.gyro - (clean.imu.gyro - s.bias_gyro0) - gt.b_g
    eta_a = noisy.imu.acc - (clean.imu.acc - s.bias_acc0) - gt.b_a
    p, dt = s.imu_params, 1 / s.imu_rate_hz
    np.testing.assert_allclose(eta_g.std(axis=0), p.gyro_noise_density / np.sqrt(dt), rtol=0.05)
    np.testing.assert_allclose(eta_a.std(axis=0), p.accel_noise_density / np.sqrt(dt), rtol=0.05)
    np.testing.assert_allclose(gt.b_g[0], s.bias_gyro0)
    assert np.abs(gt.b_a[-1] - gt.b_a[0]).max() > 0  # the biases walk
    again = simulate(scenario("figure-eight", seed=4, duration=20.0), camera_noise=False)
    np.testing.assert_array_equal(again.imu.acc, noisy.imu.acc)
    other = simulate(scenario("figure-eight", seed=5, duration=20.0), camera_noise=False)
    assert not np.array_equal(other.imu.acc, noisy.imu.acc)
    # ground truth quaternions are unit, w >= 0, and R_WB agrees with the truth trajectory
    np.testing.assert_allclose(np.linalg.norm(gt.q, axis=1), 1, atol=1e-15)
    np.testing.assert_allclose(gt.R, truth_trajectory(s).R[: len(gt)], atol=1e-15)


def test_written_dataset_preintegrates_to_its_ground_truth(tmp_path):
    """End to end through the files: simulate (noise off), write EuRoC, read back, preintegrate between
    consecutive camera frames with previo.imu.preintegrate_interval: the ground truth at the next frame
    is reproduced to 1e-9."""
    from previo.datasets import load_euroc, write_euroc
    from previo.imu import preintegrate_interval

    s = scenario("standstill-start", seed=2, duration=10.0)
    write_euroc(simulate(s, imu_noise=False, camera_noise=False), tmp_path)
    d = load_euroc(tmp_path)
    gt, imu, frames = d.ground_truth, d.imu, d.frames.t_ns
    at = gt.interpolate(frames)  # frames fall on IMU stamps: interpolation returns the stored states
    err = 0.0
    for i in range(len(frames) - 1):
        pim = preintegrate_interval(d.calibration.imu, imu.t_ns, imu.acc, imu.gyro, int(frames[i]), int(frames[i + 1]),
                                    at.b_a[i], at.b_g[i])
        R, p, v = pim.predict(at.R[i], at.p[i], at.v[i], at.b_a[i], at.b_g[i])
        err = max(err, np.abs(R - at.R[i + 1]).max(), np.abs(p - at.p[i + 1]).max(), np.abs(v - at.v[i + 1]).max())
    assert err < 1e-9, err
