"""Simulation: trajectories (previo.sim.trajectory), IMU and camera synthesis, scenarios, dataset writing.
See docs/sim.md."""
