"""`previo sim SCENARIO --out DIR [--seed N] [--duration S] [--render] [--rosbag ros1|ros2]`: simulate a
scenario and write it in the EuRoC ASL layout (docs/sim.md), with the feature-track file and the simulated
truth; --render adds cam0 images rendered along the true motion (previo.sim.render, as `previo demo`)."""

from __future__ import annotations

import argparse
import os
import time

from previo.datasets import write_euroc, write_rosbag
from previo.datasets.csvio import progress_bars
from previo.sim import SCENARIOS, scenario, simulate


def _render(s, data, mav0: str, quiet: bool) -> None:
    """cam0/data/<t_ns>.png at the scenario's camera stamps (the same stamps as the tracks)."""
    import sys

    from previo.sim.render import render_sequence
    from previo.sim.simulate import truth_trajectory

    times = (s.camera_stamps - s.t0_ns) * 1e-9
    bar = None
    if not quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(times), unit="frame", desc="render", leave=False)
    render_sequence(truth_trajectory(s), times, data.calibration, mav0, seed=s.seed, t0_ns=s.t0_ns,
                    progress=(lambda i, n: bar.update(1)) if bar is not None else None)
    if bar is not None:
        bar.close()


def run(args: argparse.Namespace) -> int:
    if os.path.exists(args.out) and not os.path.isdir(args.out):  # checked before the simulation runs
        raise ValueError(f"--out {args.out} is a file, not a folder")
    start = time.perf_counter()
    s = scenario(args.scenario, seed=args.seed, duration=args.duration)
    if args.render and s.vision.camera.resolution is None:
        raise ValueError(f"scenario '{s.name}' has a bearings-only camera (no image size): it cannot be rendered")
    data = simulate(s, imu_noise=not args.no_imu_noise, camera_noise=not args.no_camera_noise,
                    progress=not args.quiet)
    with progress_bars(not args.quiet):  # write_table's bars too
        mav0 = write_euroc(data, args.out, progress=not args.quiet)
    written = [mav0]
    if args.render:
        _render(s, data, mav0, args.quiet)
    if args.rosbag:
        ros1 = args.rosbag == "ros1"
        written.append(write_rosbag(data, os.path.join(args.out, "imu.bag" if ros1 else "imu_ros2"), ros1=ros1,
                                    progress=not args.quiet))
    if not args.quiet:
        print(data.summary())
    print(f"wrote {', '.join(written)} ({time.perf_counter() - start:.1f} s)")
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", choices=list(SCENARIOS), metavar="SCENARIO",
                   help="one of: " + ", ".join(SCENARIOS))
    p.add_argument("--out", required=True, help="output folder (mav0/ is created inside)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default: %(default)s)")
    p.add_argument("--duration", type=float, default=None, help="seconds (default: the scenario's)")
    p.add_argument("--no-imu-noise", action="store_true", help="exact IMU samples, constant biases")
    p.add_argument("--no-camera-noise", action="store_true", help="exact observations, no outliers")
    p.add_argument("--render", action="store_true", help="also render the cam0 images (752x480 PNGs of a textured "
                   "room, ~0.35 MB and ~0.1 s per frame; `previo run` then uses them through the front-end)")
    p.add_argument("--rosbag", choices=["ros1", "ros2"], default=None,
                   help="also write the IMU stream as a ROS bag (OUT/imu.bag or OUT/imu_ros2/, topic /imu0)")
    p.add_argument("--quiet", action="store_true", help="no progress bars or summary")
    p.set_defaults(func=run)
