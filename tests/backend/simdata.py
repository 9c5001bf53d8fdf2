"""Simulated EuRoC-like sequences for the back-end tests (previo.sim), ~40 features per keyframe."""

from __future__ import annotations

import dataclasses

import numpy as np

import previo.sim as sim
from previo.backend import KeyframeState
from previo.geometry.rotations import quat_to_rot

# Prior at the first keyframe: gauge (position, yaw) tight, velocity and biases loose.
P0 = np.diag([1e-6] * 3 + [1e-6] * 3 + [1e-4] * 3 + [1e-4] * 3 + [1e-6] * 3)


def simulate(seed: int, duration: float, outliers: bool = False, scenario: str = "euroc-like"):
    sc = sim.scenario(scenario, seed=seed, duration=duration)
    vision = dataclasses.replace(sc.vision, max_features=40, outlier_fraction=sc.vision.outlier_fraction if outliers else 0.0)
    d = sim.simulate(dataclasses.replace(sc, vision=vision))
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = d.calibration.R_BC, d.calibration.t_BC
    return d, T


def truth_state(gt, k: int) -> KeyframeState:
    return KeyframeState(quat_to_rot(gt.q[k]), gt.p[k], gt.v[k], gt.b_a[k], gt.b_g[k])


def truth_at(gt, t_ns: np.ndarray) -> list:
    idx = np.searchsorted(gt.t_ns, t_ns)
    assert np.all(gt.t_ns[idx] == t_ns), "keyframe stamps must be IMU stamps"
    return [truth_state(gt, int(k)) for k in idx]
