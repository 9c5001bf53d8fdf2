"""Named scenarios: `scenario(name, seed=0, duration=None) -> Scenario` (docs/sim.md lists them).

A Scenario holds everything `previo.sim.simulate` needs: the trajectory (t = 0 at the first sample), rates,
IMU noise and initial biases, camera and T_BC, landmarks and the camera-noise model. Fields can be changed
with dataclasses.replace before simulating. Random choices come from independent streams of the seed
(`streams(seed)`), so the trajectory of a seed does not depend on the duration or on the noise drawn.
"""

from __future__ import annotations

import copy
import importlib
from dataclasses import dataclass

import numpy as np

from previo import ImuParams
from previo.datasets.camera import (
    EUROC_CAM0,
    EUROC_CAMERA_RATE_HZ,
    EUROC_T_BC,
    CameraModel,
)
from previo.geometry.rotations import quat_to_rot
from previo.sim.trajectory import ContinuousTrajectory, Signal, SmoothTrajectory
from previo.sim.vision import VisionConfig, room_landmarks

# EuRoC imu0/sensor.yaml (ADIS16448)
EUROC_IMU = {"gyro_noise_density": 1.6968e-04, "accel_noise_density": 2.0e-3, "gyro_random_walk": 1.9393e-05,
                 "accel_random_walk": 3.0e-3}

# Body x up, camera looking along body z (EuRoC's VI-sensor mounting): R_base maps body x to world z,
# body z to world x, so yaw = 0 looks along +x at the wall x = +3.
R_LOOK = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])

DEFAULT_T0_NS = 1_000_000_000_000_000_000  # 2001-09-09: epoch-sized stamps, as in real recordings


@dataclass
class Scenario:
    """A simulation set-up: trajectory (t = 0 at t0_ns), duration [s], IMU and camera rates [Hz], IMU noise
    (ImuParams, also the gravity magnitude), initial biases, camera set-up (VisionConfig: camera model,
    T_BC, noise, tracker) and landmarks (P, 3) in the world. Stamps are integer multiples of the sample
    periods from t0_ns."""

    name: str
    seed: int
    trajectory: ContinuousTrajectory
    duration: float
    imu_rate_hz: float
    camera_rate_hz: float
    imu_params: ImuParams
    bias_acc0: np.ndarray
    bias_gyro0: np.ndarray
    vision: VisionConfig
    landmarks: np.ndarray
    t0_ns: int = DEFAULT_T0_NS

    @property
    def imu_stamps(self) -> np.ndarray:
        """IMU stamps t0 .. t0 + duration inclusive, plus one beyond (the end of the last held interval)."""
        step = round(1e9 / self.imu_rate_hz)
        n = round(self.duration * 1e9 / step)
        return self.t0_ns + step * np.arange(n + 2, dtype=np.int64)

    @property
    def camera_stamps(self) -> np.ndarray:
        step = round(1e9 / self.camera_rate_hz)
        n = round(self.duration * 1e9 / step)
        return self.t0_ns + step * np.arange(n + 1, dtype=np.int64)


def streams(seed: int) -> dict:
    """Independent generators for the parts of a simulation."""
    names = ("trajectory", "landmarks", "biases", "imu", "camera")
    return dict(zip(names, (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(len(names)))))


def _imu_params() -> ImuParams:
    return ImuParams(**EUROC_IMU)


def _euroc_vision() -> VisionConfig:
    return VisionConfig(camera=copy.deepcopy(EUROC_CAM0), T_BC=EUROC_T_BC.copy(), pixel_sigma=1.0,
                        outlier_fraction=0.02)


def _base(name, seed, traj, duration, rng, **kw) -> Scenario:
    """A EuRoC-like set-up (200 Hz IMU with EuRoC noise, cam0 at 20 Hz, room landmarks) around traj."""
    b = rng["biases"]
    fields = {"imu_rate_hz": 200.0, "camera_rate_hz": EUROC_CAMERA_RATE_HZ, "imu_params": _imu_params(),
                  "bias_acc0": b.normal(0.0, 0.05, 3), "bias_gyro0": b.normal(0.0, 0.02, 3), "vision": _euroc_vision(),
                  "landmarks": room_landmarks(rng["landmarks"])}
    fields.update(kw)
    return Scenario(name=name, seed=seed, trajectory=traj, duration=duration, **fields)


def _room_flight(r: np.random.Generator, duration: float, ramp_start=None) -> SmoothTrajectory:
    """Sum of three sinusoids per axis about (0, 0, 1.4): |x|, |y| <= 1.9 m, z in [0.6, 2.2] m, speed
    up to ~2 m/s; yaw a slow sweep plus oscillation (rates up to ~1.5 rad/s), pitch and roll small."""
    freq = np.array([[0.43, 0.37, 0.51], [1.03, 0.89, 1.21], [1.71, 1.51, 1.91]]) * r.uniform(0.9, 1.1, (3, 3))
    amp = np.array([[1.1, 1.1, 0.45], [0.5, 0.5, 0.2], [0.2, 0.2, 0.1]])
    ph = r.uniform(0, 2 * np.pi, (3, 3))
    pos = Signal([0.0, 0.0, 1.4], amp=amp, freq=freq, phase=ph, ramp_start=ramp_start, ramp_length=2.0)
    afreq = np.array([[0.47, 0.9, 1.1], [1.3, 1.7, 1.9]]) * r.uniform(0.9, 1.1, (2, 3))
    aamp = np.array([[1.5, 0.08, 0.08], [0.45, 0.04, 0.04]])
    aph = r.uniform(0, 2 * np.pi, (2, 3))
    yaw0 = r.uniform(-np.pi, np.pi)
    ang = Signal([yaw0, 0.0, 0.0], c1=[0.15 * r.choice([-1, 1]), 0, 0], amp=aamp, freq=afreq, phase=aph,
                 ramp_start=ramp_start, ramp_length=2.0)
    return SmoothTrajectory(pos, ang, duration, R_LOOK)


def _euroc_like(seed, duration, r):
    return _base("euroc-like", seed, _room_flight(r["trajectory"], duration), duration, r)


def _standstill_start(seed, duration, r):
    """Still for the first 4 s (as EuRoC), then a 2 s smooth (C2) start into the room flight."""
    return _base("standstill-start", seed, _room_flight(r["trajectory"], duration, ramp_start=4.0), duration, r)


def _long_run(seed, duration, r):
    return _base("long-run", seed, _room_flight(r["trajectory"], duration), duration, r)


def _figure_eight(seed, duration, r):
    """x = 1.8 sin(w t), y = 1.2 sin(2 w t), z = 1.4 + 0.2 sin(3 w t), period 2 pi / w = 12 s; yaw oscillates
    +-1 rad around a random heading (camera on the walls)."""
    w = 2 * np.pi / 12.0
    ph0 = r["trajectory"].uniform(0, 2 * np.pi)
    pos = Signal([0.0, 0.0, 1.4], amp=[[1.8, 0, 0], [0, 1.2, 0], [0, 0, 0.2]],
                 freq=[[w, w, w], [2 * w, 2 * w, 2 * w], [3 * w, 3 * w, 3 * w]], phase=[[0, 0, 0], [0, 0, 0], [0, 0, 0]])
    ang = Signal([ph0, 0.0, 0.0], amp=[[1.0, 0.05, 0.05]], freq=[[w, 2 * w, 2 * w]], phase=[[0.0, 0.5, 1.0]])
    return _base("figure-eight", seed, SmoothTrajectory(pos, ang, duration, R_LOOK), duration, r)


def _constant_velocity(seed, duration, r):
    """Straight line at constant velocity (0.12, 0.08, 0.01) m/s from (-2.4, -1.6, 1.2), constant attitude
    (Martinelli Table I: infinitely many solutions). 40 s stays inside the room."""
    yaw = r["trajectory"].uniform(-0.5, 0.5)
    pos = Signal([-2.4, -1.6, 1.2], c1=[0.12, 0.08, 0.01])
    return _base("constant-velocity", seed, SmoothTrajectory(pos, Signal([yaw, 0.0, 0.0]), duration, R_LOOK), duration, r)


def _constant_acceleration(seed, duration, r):
    """Constant acceleration (0.06, 0.04, 0.01) m/s^2 from (-2.5, -2, 1.2) at (0.1, 0, 0) m/s, constant
    attitude (Table I: two solutions). 10 s stays inside the room."""
    yaw = r["trajectory"].uniform(-0.5, 0.5)
    pos = Signal([-2.5, -2.0, 1.2], c1=[0.1, 0.0, 0.0], c2=[0.06, 0.04, 0.01])
    return _base("constant-acceleration", seed, SmoothTrajectory(pos, Signal([yaw, 0.0, 0.0]), duration, R_LOOK),
                 duration, r)


def _pure_rotation(seed, duration, r):
    """Fixed position (0, 0, 1.4); yaw, pitch, roll oscillate (rates up to ~1.3 rad/s)."""
    t = r["trajectory"]
    ang = Signal([t.uniform(-np.pi, np.pi), 0.0, 0.0], c1=[0.2, 0, 0], amp=[[1.0, 0.3, 0.3]],
                 freq=[[0.8, 1.1, 1.3]], phase=[t.uniform(0, 2 * np.pi, 3)])
    return _base("pure-rotation", seed, SmoothTrajectory(Signal([0.0, 0.0, 1.4]), ang, duration, R_LOOK), duration, r)


# Martinelli, section VI.1-VI.2: IMU at 100 Hz with P_Omega = (1 deg/s)^2, P_A = (1 cm/s^2)^2 per sample
# (densities sigma_d sqrt(dt)); biases start at 0.05 mu m/s^2 and 0.5 mu deg/s (mu = [1,1,1]/sqrt(3)) and
# walk with variance (50 deg/h)^2 (gyro) and (1 m/h^2)^2 (accel) at 100 s; camera = IMU up to the
# calibration error t = [0.002, -0.003, 0.004] m, q = 1 - 2.3e-5 + (3.5 i - 5.2 j + 2.6 k) 1e-3; two point
# features at the origin and at (p_x, 0, p_z) = (2, 0, 1) m; bearings every 0.1 s with (1 deg)^2 noise.
MARTINELLI_DT = 0.01


def martinelli_imu_params() -> ImuParams:
    dt = MARTINELLI_DT
    return ImuParams(gyro_noise_density=np.deg2rad(1.0) * np.sqrt(dt), accel_noise_density=0.01 * np.sqrt(dt),
                     gyro_random_walk=np.deg2rad(50.0 / 3600.0) / np.sqrt(100.0),
                     accel_random_walk=(1.0 / 3600.0**2) / np.sqrt(100.0), gravity=9.81)


def _martinelli_vi(seed, duration, r):
    mod = importlib.import_module("previo.sim.martinelli_vi")  # written and owned by the initialization work
    traj = mod.martinelli_vi_trajectory(seed, duration)
    mu = np.ones(3) / np.sqrt(3.0)
    T_BC = np.eye(4)
    T_BC[:3, :3] = quat_to_rot(np.array([1 - 2.3e-5, 3.5e-3, -5.2e-3, 2.6e-3]))
    T_BC[:3, 3] = [0.002, -0.003, 0.004]
    vision = VisionConfig(camera=CameraModel((1.0, 1.0, 0.0, 0.0)), T_BC=T_BC, outlier_fraction=0.0,
                          max_features=2, mean_track_length=np.inf, bearing_sigma=np.deg2rad(1.0))
    return Scenario(name="martinelli-vi", seed=seed, trajectory=traj, duration=traj.duration, imu_rate_hz=100.0,
                    camera_rate_hz=10.0, imu_params=martinelli_imu_params(), bias_acc0=0.05 * mu,
                    bias_gyro0=np.deg2rad(0.5) * mu, vision=vision,
                    landmarks=np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 1.0]]))


# name -> (builder, default duration [s])
SCENARIOS = {
    "euroc-like": (_euroc_like, 60.0),
    "figure-eight": (_figure_eight, 60.0),
    "martinelli-vi": (_martinelli_vi, None),
    "standstill-start": (_standstill_start, 60.0),
    "constant-velocity": (_constant_velocity, 40.0),
    "constant-acceleration": (_constant_acceleration, 10.0),
    "pure-rotation": (_pure_rotation, 30.0),
    "long-run": (_long_run, 3600.0),
}


def scenario(name: str, seed: int = 0, duration: float | None = None) -> Scenario:
    """The named scenario for a seed; duration [s] overrides the scenario's default."""
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario '{name}' (known: {', '.join(SCENARIOS)})")
    if duration is not None and not duration > 0:
        raise ValueError(f"duration must be positive, got {duration}")
    build, default = SCENARIOS[name]
    d = duration if duration is not None else default
    return build(seed, d, streams(seed))

