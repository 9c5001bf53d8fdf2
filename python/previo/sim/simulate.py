"""`simulate(scenario) -> Dataset`: the scenario's trajectory made exact for the zero-order-hold IMU
(discretize on the IMU stamps), IMU samples with noise and walking biases, camera tracks, and the ground
truth at every IMU stamp (p, q, v, b_g, b_a), in the same in-memory form as a real recording.
"""

from __future__ import annotations

from previo.datasets.calibration import Calibration
from previo.datasets.dataset import Dataset
from previo.datasets.frames import Frames
from previo.datasets.trajectory import Trajectory
from previo.geometry.rotations import rot_to_quat
from previo.sim.imu import synthesize_imu
from previo.sim.scenarios import Scenario, streams
from previo.sim.trajectory import PiecewiseTrajectory, discretize
from previo.sim.vision import simulate_tracks


def truth_trajectory(s: Scenario) -> PiecewiseTrajectory:
    """The ground-truth motion: the scenario trajectory discretized on the IMU stamps (docs/sim.md)."""
    t = s.imu_stamps
    return discretize(s.trajectory, (t - t[0]) * 1e-9)


def simulate(s: Scenario, imu_noise: bool = True, camera_noise: bool = True, progress: bool = False) -> Dataset:
    """Simulates the scenario. imu_noise=False: exact samples with constant biases (bias_acc0, bias_gyro0);
    camera_noise=False: exact observations, no outliers. Deterministic for a given scenario seed."""
    rng = streams(s.seed)
    t = s.imu_stamps
    truth = truth_trajectory(s)
    sim = synthesize_imu(truth, t, s.imu_params, rng["imu"], s.bias_acc0, s.bias_gyro0, noise=imu_noise)
    n = len(sim.imu)
    gt = Trajectory(t[:n], truth.p[:n], rot_to_quat(truth.R[:n]), truth.v[:n], sim.bias_gyro, sim.bias_acc)
    frames_t = s.camera_stamps
    tracks, landmarks = simulate_tracks(truth, frames_t, s.t0_ns, s.landmarks, s.vision, rng["camera"],
                                        noise=camera_noise, progress=progress)
    cal = Calibration(s.vision.camera, s.vision.T_BC, s.camera_rate_hz, s.imu_params, s.imu_rate_hz)
    return Dataset(f"{s.name}-seed{s.seed}", sim.imu, cal, Frames(frames_t), tracks, gt, landmarks,
                   meta={"scenario": s.name, "seed": str(s.seed), "duration_s": repr(s.duration)})
