"""The scenario registry: the documented names, arguments, determinism, the martinelli-vi wiring."""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest
from previo.geometry.rotations import so3_exp
from previo.sim import SCENARIOS, PiecewiseTrajectory, scenario, simulate
from previo.sim.scenarios import martinelli_imu_params

NAMES = ["euroc-like", "figure-eight", "martinelli-vi", "standstill-start", "constant-velocity",
         "constant-acceleration", "pure-rotation", "long-run"]


def test_registry_has_the_issue_names():
    assert list(SCENARIOS) == NAMES


def test_arguments_are_checked():
    with pytest.raises(ValueError, match="unknown scenario 'nope'.*euroc-like"):
        scenario("nope")
    with pytest.raises(ValueError, match="duration must be positive"):
        scenario("euroc-like", duration=0)
    s = scenario("figure-eight", seed=3, duration=7.5)
    assert s.duration == 7.5 and s.seed == 3
    assert len(s.imu_stamps) == 1502 and len(s.camera_stamps) == 151  # inclusive ends, +1 IMU stamp beyond
    assert np.all(np.diff(s.imu_stamps) == 5_000_000)


def test_seed_streams_are_independent_of_duration():
    a, b = scenario("euroc-like", seed=9, duration=10), scenario("euroc-like", seed=9, duration=30)
    t = np.linspace(0, 10, 50)
    np.testing.assert_array_equal(a.trajectory.evaluate(t).p, b.trajectory.evaluate(t).p)
    np.testing.assert_array_equal(a.landmarks, b.landmarks)
    c = scenario("euroc-like", seed=10, duration=10)
    assert not np.array_equal(a.trajectory.evaluate(t).p, c.trajectory.evaluate(t).p)


@pytest.mark.parametrize("name", [n for n in NAMES if n not in ("martinelli-vi", "long-run")])
def test_every_scenario_simulates_with_tracks_in_view(name):
    d = simulate(scenario(name, seed=1, duration=3.0))
    assert len(d.imu) == 601 and len(d.ground_truth) == 601 and d.tracks.num_frames == 61
    assert d.tracks.observations_per_frame().min() >= 30, name


def test_long_run_is_one_hour():
    s = scenario("long-run")
    assert s.duration == 3600.0 and len(s.imu_stamps) == 720_002
    st = s.trajectory.evaluate(np.linspace(0, 3600, 20001))
    assert np.all(np.abs(st.p[:, :2]) < 2.0)  # stays in the room for the whole hour


@pytest.fixture()
def fake_martinelli(monkeypatch):
    """Stand-in for previo.sim.martinelli_vi (owned by the initialization work): 100 Hz held accelerations
    and rates from the paper's initial state."""

    def martinelli_vi_trajectory(seed, duration):
        duration = 5.0 if duration is None else duration
        rng = np.random.default_rng(seed)
        n = round(duration * 100)
        t = np.arange(n + 1) * 0.01
        return PiecewiseTrajectory.from_inputs(t, np.eye(3), [0.5, 0.5, 0.5], [0.1, 0.1, 0.1],
                                               rng.normal(0, 1.0, (n, 3)), rng.normal(0, np.deg2rad(10), (n, 3)))

    mod = types.ModuleType("previo.sim.martinelli_vi")
    mod.martinelli_vi_trajectory = martinelli_vi_trajectory
    monkeypatch.setitem(sys.modules, "previo.sim.martinelli_vi", mod)
    return martinelli_vi_trajectory


def test_martinelli_vi_wiring(fake_martinelli):
    s = scenario("martinelli-vi", seed=1)
    assert s.imu_rate_hz == 100.0 and s.camera_rate_hz == 10.0 and s.duration == 5.0
    np.testing.assert_array_equal(s.landmarks, [[0, 0, 0], [2, 0, 1]])
    mu = np.ones(3) / np.sqrt(3)
    np.testing.assert_allclose(s.bias_acc0, 0.05 * mu)
    np.testing.assert_allclose(s.bias_gyro0, np.deg2rad(0.5) * mu)
    # camera-IMU error of section VI.1: roll 0.4, pitch -0.6, yaw 0.3 deg (small-angle check on R_BC)
    R = s.vision.T_BC[:3, :3]
    np.testing.assert_allclose([R[2, 1], R[0, 2], R[1, 0]], np.deg2rad([0.4, -0.6, 0.3]), atol=2e-4)
    # the per-sample sigmas of VI.2: (1 deg/s)^2 and (1 cm/s^2)^2 at dt = 0.01; bias variances at 100 s
    p = martinelli_imu_params()
    assert p.gyro_noise_density / np.sqrt(0.01) == pytest.approx(np.deg2rad(1.0))
    assert p.accel_noise_density / np.sqrt(0.01) == pytest.approx(0.01)
    assert p.gyro_random_walk**2 * 100 == pytest.approx(np.deg2rad(50 / 3600) ** 2)
    assert p.accel_random_walk**2 * 100 == pytest.approx((1 / 3600**2) ** 2)
    clean = simulate(s, imu_noise=False, camera_noise=False)
    traj = fake_martinelli(1, None)
    # the held 100 Hz inputs come back exactly (gyro = omega + b_g; acc = R^T (a - g) + b_a); the sample
    # at t = duration holds the extrapolated last segment
    assert len(clean.imu) == 501
    np.testing.assert_allclose(clean.imu.gyro[:500] - s.bias_gyro0, traj.omega, atol=1e-12)
    acc = np.einsum("kji,kj->ki", traj.R[:-1], traj.a + [0, 0, 9.81])
    np.testing.assert_allclose(clean.imu.acc[:500] - s.bias_acc0, acc, atol=1e-12)
    tr = simulate(s).tracks
    assert tr.num_frames == 51 and tr.num_observations == 102 and tr.num_tracks == 2  # both points, always
    assert np.all(np.isnan(tr.uv))


def test_martinelli_vi_scenario_uses_its_module():
    from previo.sim import martinelli_vi as mod

    s = scenario("martinelli-vi", seed=1)
    assert isinstance(s.trajectory, type(mod.martinelli_vi_trajectory(1, None)))
    d = simulate(s, imu_noise=False, camera_noise=False)
    assert abs(d.imu.rate_hz - 100.0) < 1e-6
    st = s.trajectory.evaluate(np.zeros(1))
    np.testing.assert_allclose(st.p[0], [0.5, 0.5, 0.5])
    np.testing.assert_allclose(st.v[0], [0.1, 0.1, 0.1])
    np.testing.assert_allclose(st.R[0], so3_exp(np.zeros(3)), atol=1e-12)
