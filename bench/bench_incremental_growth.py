"""Growth of the incremental smoother over the whole run (docs/incremental_smoothing.md): per-update time
and memory at 600, 3000 and 12000 keyframes of a simulated figure-eight (10 Hz keyframes, ~40 features
per frame, 1 px), the cost of an update against the length of the run. --reobserved gives every
observation of one simulated point the same landmark id (all revisits tied together).

Per-update times are wall times of add_keyframe, medians and p95 over the run's last 10% of updates (and
over all); memory: the doubles the Bayes tree holds (conditionals, cached separator information, factors)
and the process's peak RSS.

Run: python bench/bench_incremental_growth.py [--keyframes 600 3000 12000] [--reobserved]"""

from __future__ import annotations

import argparse
import dataclasses
import resource
import time

import numpy as np
from previo import sim
from previo.backend import IncrementalSmoother, KeyframeState, incremental_options, vision_options
from previo.backend.keyframes import ImuStream, frames_of
from previo.geometry.rotations import quat_to_rot
from previo.sim.reobserved import one_id_per_point

P0 = np.diag([1e-6] * 6 + [1e-4] * 3 + [1e-4] * 3 + [1e-6] * 3)


def run(keyframes: int, reobserved: bool):
    duration = keyframes / 10.0
    sc = sim.scenario("figure-eight", seed=0, duration=duration)
    sc = dataclasses.replace(sc, vision=dataclasses.replace(sc.vision, max_features=40, outlier_fraction=0.0))
    d = sim.simulate(sc)
    if reobserved:
        d.tracks = one_id_per_point(d.tracks, d.landmarks, sc.landmarks)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = d.calibration.R_BC, d.calibration.t_BC
    gt, imu = d.ground_truth, d.imu
    x0 = KeyframeState(quat_to_rot(gt.q[0]), gt.p[0], gt.v[0], gt.b_a[0], gt.b_g[0])
    stream = ImuStream(imu.t_ns, imu.acc, imu.gyro)
    frames = [f for f in frames_of(d.tracks)[::2] if stream.t[0] <= f[0] <= stream.t[-1]]
    opt = incremental_options(relinearize_threshold=0.05, passes=1)  # the C++ defaults (as bench_backend)
    s = IncrementalSmoother(vision_options(T, 1 / 458.0, "landmark", "none"), opt)
    s.initialize(frames[0][0] * 1e-9, x0, P0, frames[0][1], frames[0][2])
    times = []
    for (ta, _, _), (t, ids, uv) in zip(frames, frames[1:], strict=False):
        x = s.latest.x
        pim = stream.preintegrate(d.calibration.imu, ta, t, x.bias_acc, x.bias_gyro)
        t0 = time.perf_counter()
        s.add_keyframe(t * 1e-9, pim, ids, uv)
        times.append(time.perf_counter() - t0)
    return np.array(times), s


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
