"""Growth of the incremental smoother over the whole run (docs/incremental_smoothing.md): per-update time
and memory at 600, 3000 and 12000 keyframes of a simulated figure-eight (10 Hz keyframes, ~40 features
per frame, 1 px), the cost of an update against the length of the run. --reobserved gives every
observation of one simulated point the same landmark id (all revisits tied together).

The keyframe stream and the smoother's options are bench_backend.py's (`incremental_stream`, the C++
defaults). Per-update times are wall times of add_keyframe, medians and p95 over the run's last 10% of updates (and
over all); memory: the doubles the Bayes tree holds (conditionals, cached separator information, factors)
and the process's peak RSS.

Run: python bench/bench_incremental_growth.py [--keyframes 600 3000 12000] [--reobserved]"""

from __future__ import annotations

import argparse
import dataclasses
import resource

import numpy as np
from bench_backend import P0, incremental_stream
from previo import sim
from previo.backend import KeyframeState
from previo.geometry.rotations import quat_to_rot
from previo.sim.reobserved import one_id_per_point


def run(keyframes: int, reobserved: bool):
    sc = sim.scenario("figure-eight", seed=0, duration=keyframes / 10.0)
    sc = dataclasses.replace(sc, vision=dataclasses.replace(sc.vision, max_features=40, outlier_fraction=0.0))
    d = sim.simulate(sc)
    if reobserved:
        d.tracks = one_id_per_point(d.tracks, d.landmarks, sc.landmarks)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = d.calibration.R_BC, d.calibration.t_BC
    gt = d.ground_truth
    x0 = KeyframeState(quat_to_rot(gt.q[0]), gt.p[0], gt.v[0], gt.b_a[0], gt.b_g[0])
    times, _, _, s = incremental_stream(d.calibration.imu, T, d.imu, d.tracks, x0, P0, model="landmark")
    return times, s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keyframes", type=int, nargs="+", default=[600, 3000, 12000])
    ap.add_argument("--reobserved", action="store_true")
    args = ap.parse_args(argv)
    print(f"incremental smoother, landmark model, figure-eight, {'re-observed points' if args.reobserved else 'one id per track'}")
    print(f"{'keyframes':>9} {'last 10%: median ms':>20} {'p95 ms':>7} {'all: median ms':>15} {'p95 ms':>7} "
          f"{'tree MB':>8} {'KB / keyframe':>13} {'peak RSS MB':>11}")
    for n in args.keyframes:
        t, s = run(n, args.reobserved)
        tail = t[-max(1, len(t) // 10):]
        mb = s.stored_values * 8e-6
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"{s.num_keyframes:9d} {np.median(tail) * 1e3:20.2f} {np.percentile(tail, 95) * 1e3:7.2f} "
              f"{np.median(t) * 1e3:15.2f} {np.percentile(t, 95) * 1e3:7.2f} {mb:8.1f} {mb * 1e3 / s.num_keyframes:13.1f} "
              f"{rss:11.0f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
