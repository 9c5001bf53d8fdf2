"""Session fixtures: the rendered scenes of frontend_scene.py, rendered once."""

from __future__ import annotations

import numpy as np
import pytest
from frontend_scene import (
    Scene,
    StaticTrajectory,
    equidistant_calibration,
    looking_around,
    make_scene,
)
from previo.datasets.calibration import Calibration


@pytest.fixture(scope="session")
def radtan_scene() -> Scene:
    """3 s at 20 Hz, EuRoC cam0 (pinhole + radial-tangential)."""
    return make_scene(Calibration.euroc_default(), looking_around(3.0), np.arange(60) * 0.05)


@pytest.fixture(scope="session")
def equidistant_scene() -> Scene:
    """2 s at 20 Hz, equidistant camera."""
    return make_scene(equidistant_calibration(), looking_around(2.0), np.arange(40) * 0.05)


@pytest.fixture(scope="session")
def burst_scene() -> Scene:
    """1.5 s of fast yaw swings (peak body rate 3.5 rad/s, ~80 px of image motion per frame)."""
    return make_scene(Calibration.euroc_default(), looking_around(1.5, yaw_amp=0.8, yaw_freq=4.5),
                      np.arange(30) * 0.05)


@pytest.fixture(scope="session")
def static_scene() -> Scene:
    """2 s of a vehicle that never moves (image noise and exposure flicker only)."""
    return make_scene(Calibration.euroc_default(), StaticTrajectory(), np.arange(40) * 0.05)
