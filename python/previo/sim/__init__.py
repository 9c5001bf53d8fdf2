"""Simulation (docs/sim.md): trajectories with exact derivatives, IMU samples exact for the zero-order-hold
model of Forster eq. (24), camera tracks, named scenarios; `simulate` returns a previo.datasets.Dataset and
previo.datasets.write_euroc writes it in the EuRoC layout."""

from previo.sim.imu import ImuSimulation, synthesize_imu
from previo.sim.scenarios import SCENARIOS, Scenario, scenario
from previo.sim.simulate import simulate, truth_trajectory
from previo.sim.trajectory import (
                                   ContinuousTrajectory,
                                   PiecewiseTrajectory,
                                   Signal,
                                   SmoothTrajectory,
                                   TrajectorySample,
                                   discretize,
)
from previo.sim.vision import VisionConfig, room_landmarks, simulate_tracks

__all__ = [
                                   "SCENARIOS",
                                   "ContinuousTrajectory",
                                   "ImuSimulation",
                                   "PiecewiseTrajectory",
                                   "Scenario",
                                   "Signal",
                                   "SmoothTrajectory",
                                   "TrajectorySample",
                                   "VisionConfig",
                                   "discretize",
                                   "room_landmarks",
                                   "scenario",
                                   "simulate",
                                   "simulate_tracks",
                                   "synthesize_imu",
                                   "truth_trajectory",
]
