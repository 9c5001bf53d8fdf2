"""Session fixtures: short rendered EuRoC-layout sequences (previo.sim.render_dataset), rendered once."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from previo.sim.render_dataset import write_rendered_euroc
from previo.sim.scenarios import R_LOOK, scenario
from previo.sim.trajectory import Signal, SmoothTrajectory


@pytest.fixture(scope="session")
def rendered_flight(tmp_path_factory) -> str:
    """7 s of the standstill-start scenario (still for 4 s, then a smooth start into the room flight)."""
    return write_rendered_euroc(scenario("standstill-start", 0, 7.0), tmp_path_factory.mktemp("flight"))


@pytest.fixture(scope="session")
def rendered_still(tmp_path_factory) -> str:
    """3 s of a vehicle that never moves (the first 3 s of standstill-start): image and IMU noise only."""
    return write_rendered_euroc(scenario("standstill-start", 1, 3.0), tmp_path_factory.mktemp("still"))


def burst_scenario(duration: float = 6.0):
    """Still for 3 s, then yaw swings of +-0.8 rad at 4.5 rad/s (peak body rate 3.6 rad/s) with a slow drift."""
    s = scenario("standstill-start", 2, duration)
    pos = Signal([0.0, 0.0, 1.4], amp=[[0.3, 0.2, 0.1]], freq=[[1.1, 0.9, 1.3]], ramp_start=3.0, ramp_length=0.5)
    ang = Signal([0.3, 0.0, 0.0], amp=[[0.8, 0.05, 0.05]], freq=[[4.5, 1.5, 1.2]], ramp_start=3.0, ramp_length=0.5)
    return dataclasses.replace(s, name="burst", trajectory=SmoothTrajectory(pos, ang, duration, R_LOOK))


@pytest.fixture(scope="session")
def rendered_burst(tmp_path_factory) -> str:
    return write_rendered_euroc(burst_scenario(), tmp_path_factory.mktemp("burst"))


def position_errors(run_dir, groundtruth) -> np.ndarray:
    """|p_est - p_true| per pose of run_dir/trajectory.txt after an SE(3) alignment (evo)."""
    from previo.eval import ate, load_trajectory

    return ate(load_trajectory(f"{run_dir}/trajectory.txt"), load_trajectory(groundtruth)).errors
