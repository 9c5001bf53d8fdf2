"""Rendered scenes for the front-end tests (helpers; the fixtures are in conftest.py): the EuRoC cam0
calibration (and an equidistant camera) in the default 6 x 6 x 3 m room, a looking-around motion, the
rendered frames and the true poses."""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from previo.datasets.calibration import Calibration
from previo.datasets.camera import CameraModel
from previo.frontend import Frontend, FrontendConfig, camera_rotation
from previo.sim.render import Renderer, render_frames
from previo.sim.trajectory import Signal, SmoothTrajectory

# Body axes in the world (columns): IMU x up, z forward, as on the EuRoC MAV, so cam0 looks horizontally.
R_BASE = np.column_stack([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])


def looking_around(duration: float, yaw_amp: float = 1.0, yaw_freq: float = 0.9) -> SmoothTrajectory:
    """Translation up to ~0.85 m/s around (0, 0, 1.5), yaw swings of +-yaw_amp rad (rates ~0.9 rad/s
    by default), small pitch and roll: the camera sweeps the walls of the room."""
    pos = Signal([0.0, 0.0, 1.5], amp=[[0.8, 0.6, 0.3]], freq=[[0.9, 1.3, 1.1]], phase=[[0.0, 1.0, 2.0]])
    ang = Signal([0.0, 0.0, 0.0], amp=[[yaw_amp, 0.15, 0.2]], freq=[[yaw_freq, 1.5, 1.2]], phase=[[0.3, 0.0, 1.0]])
    return SmoothTrajectory(pos, ang, duration, R_BASE)


class StaticTrajectory:
    """A body at rest at p with attitude R_BASE (only evaluate(t) -> .R, .p is needed by the renderer)."""

    def __init__(self, p=(0.5, -0.5, 1.2)):
        self.p = np.asarray(p, float)

    def evaluate(self, t):
        n = len(np.atleast_1d(t))
        return SimpleNamespace(R=np.repeat(R_BASE[None], n, 0), p=np.repeat(self.p[None], n, 0))


@dataclass
class Scene:
    calibration: Calibration
    renderer: Renderer
    times: np.ndarray
    R_WB: np.ndarray
    p_WB: np.ndarray
    frames: list  # (t_ns, uint8 image)

    def hints(self) -> list:
        """R_{C_prev C_cur} of the true motion (a perfect gyro), None for the first frame."""
        R_BC = self.calibration.T_BC[:3, :3]
        return [None] + [camera_rotation(R_BC, a.T @ b) for a, b in zip(self.R_WB[:-1], self.R_WB[1:], strict=False)]


def make_scene(calibration, trajectory, times, seed=1, **render_kw) -> Scene:
    renderer = Renderer(calibration, seed=seed)
    s = trajectory.evaluate(times)
    frames = list(render_frames(renderer, trajectory, times, seed=seed, **render_kw))
    return Scene(calibration, renderer, np.asarray(times), s.R, s.p, frames)


def run(scene: Scene, config: FrontendConfig | None = None, gyro: bool = True, frames=None, hints=None):
    """The front-end's outputs on the scene's frames (or a modified list of (t_ns, image))."""
    fe = Frontend(scene.calibration, config)
    frames = scene.frames if frames is None else frames
    hints = (scene.hints() if gyro else [None] * len(frames)) if hints is None else hints
    return [fe.process(t, img, h) for (t, img), h in zip(frames, hints, strict=False)]


def equidistant_calibration() -> Calibration:
    """A 640 x 480 equidistant (Kannala-Brandt) camera, ~150 deg diagonal field of view, EuRoC T_BC."""
    cam = CameraModel((300.0, 300.0, 320.0, 240.0), "equidistant", (-0.01, 0.005, -0.002, 0.0005), (640, 480))
    base = Calibration.euroc_default()
    return Calibration(cam, base.T_BC, 20.0)
