"""A simulated recording with rendered images: the scenario's IMU, ground truth and calibration
(previo.sim.simulate, previo.datasets.write_euroc) plus cam0 images rendered along the ground-truth motion
(previo.sim.render), in the EuRoC ASL layout that previo.datasets.load_euroc and `previo run` read."""

from __future__ import annotations

import os

from previo.datasets.euroc import write_euroc
from previo.sim.render import Room, render_sequence
from previo.sim.simulate import simulate, truth_trajectory


def write_rendered_euroc(scenario, out, imu_noise: bool = True, room: Room | None = None,
                         texture_source: str = "procedural", exposure_s: float = 0.0, blur_samples: int = 5,
                         gain_sigma: float = 0.02, noise_sigma: float = 2.0, progress=None) -> str:
    """Writes out/mav0 for a previo.sim.scenarios.Scenario and returns its path. The images are rendered
    along the same discretized trajectory the IMU samples and the ground truth come from, at the
    scenario's camera stamps; the simulator's own feature tracks are not written (the front-end makes them).
    Deterministic for the scenario's seed."""
    ds = simulate(scenario, imu_noise=imu_noise)
    ds.tracks, ds.landmarks = None, None
    mav0 = write_euroc(ds, out)
    times = (scenario.camera_stamps - scenario.t0_ns) * 1e-9
    render_sequence(truth_trajectory(scenario), times, ds.calibration, mav0, room=room, texture_source=texture_source,
                    seed=scenario.seed, exposure_s=exposure_s, blur_samples=blur_samples, gain_sigma=gain_sigma,
                    noise_sigma=noise_sigma, t0_ns=scenario.t0_ns, progress=progress)
    return os.fspath(mav0)
