"""Whole-pipeline speed and accuracy (issue 7 items 5 and 6), in one process.

    python bench/bench_pipeline.py [--seconds 12] [--seed 0] [--passes 3]     (or: previo bench pipeline)
    python bench/bench_pipeline.py --accuracy [--seconds 15]                  ATE table, several sequences

Speed: a rendered standstill-start sequence (752 x 480 EuRoC cam0, 20 Hz, as `previo demo`) and the real
V1_01 tracks (../shared/data/eqvio, back-end only) run through previo.pipeline.run_dataset with
cv2.setNumThreads(1): the images once on one thread (input.prefetch off) and once with the image decoding
prefetched in a second thread (the default); each run is repeated `passes` times and per frame the least time of the
passes counts (the machines here are shared; runs are deterministic, so the frames and keyframes are the
same in every pass). The table gives medians over frames, the mean whole-frame time, and the real-time factors of
the whole run from wall and CPU time (sensor seconds / process seconds).
Targets: front-end <= 4 ms per frame, whole pipeline >= 10x real time on one core; OpenVINS documents
12.8 ms per frame for its monocular pipeline (about 4x real time at 20 Hz).

Accuracy: ATE (SE(3) alignment, evo) of trajectory.txt against the simulator's ground truth for rendered
sequences of several trajectories and seeds, beside the same scenario run on the simulator's own feature
tracks (no front-end, every input.keyframe_every-th frame a keyframe).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import cv2
import numpy as np
from previo.eval import ate, load_trajectory
from previo.pipeline import (
    Pipeline,
    PipelineConfig,
    run_dataset,
    smoothed_states,
    track_source,
)
from previo.pipeline.output import _gt
from previo.sim import scenario, simulate
from previo.sim.render_dataset import write_rendered_euroc

TRACKS = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "eqvio",
                      "V1_01_easy_first30s_tracks.csv")
if not os.path.exists(TRACKS):
    TRACKS = "/work/shared/data/eqvio/V1_01_easy_first30s_tracks.csv"


def timed_passes(dataset, passes: int, out: str, config: PipelineConfig):
    """Per-frame least times over the passes: (timing (F, 5) array, keyframe mask, best CPU s, best wall s,
    data s)."""
    best, cpu, wall = None, [], []
    for k in range(passes):
        c0, w0 = time.process_time(), time.perf_counter()
        result, _ = run_dataset(dataset, os.path.join(out, f"pass{k}"), config)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
        t = np.array(result.timing, float)
        best = t if best is None else np.fmin(best, t)
    kf = {f.t_ns for f in result.frames if f.keyframe}
    return best, np.array([r[0] in kf for r in result.timing]), min(cpu), min(wall), result.data_s


def med(x) -> float:
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else float("nan")


def speed(args) -> None:
    cv2.setNumThreads(1)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-pipeline-") as tmp:
        s = scenario("standstill-start", args.seed, args.seconds)
        data = write_rendered_euroc(s, os.path.join(tmp, "data"))
        one = PipelineConfig()
        one.input.prefetch = False
        sets = [(f"rendered {args.seconds:g} s, images, 1 thread", data, one),
                (f"rendered {args.seconds:g} s, images, prefetch", data, PipelineConfig())]
        if os.path.exists(TRACKS):
            sets.append(("real V1_01 30 s, track file", TRACKS, PipelineConfig()))
        for name, path, cfg in sets:
            t, kf, cpu, wall, data_s = timed_passes(path, args.passes, os.path.join(tmp, "out"), cfg)
            rows.append((name, len(t), int(kf.sum()), med(t[:, 1]), med(t[:, 2]), med(t[kf, 3]), med(t[:, 3]),
                         med(t[:, 4]), float(np.mean(t[:, 4])), data_s / wall, data_s / cpu))
    print(f"{'sequence':38s} {'frames':>6s} {'kf':>4s} {'load':>6s} {'front':>6s} {'back/kf':>7s} {'back/fr':>7s} "
          f"{'whole':>6s} {'mean':>6s} {'RTF run':>7s} {'RTF cpu':>7s}")
    for name, n, nk, load, fe, bk, bf, whole, mean, wall_rtf, cpu_rtf in rows:
        f = lambda v: "     -" if not np.isfinite(v) else f"{v:6.2f}"
        print(f"{name:38s} {n:6d} {nk:4d} {f(load)} {f(fe)} {f(bk):>7s} {f(bf):>7s} {f(whole)} {f(mean)} "
              f"{wall_rtf:6.1f}x {cpu_rtf:6.1f}x")
    print("ms: medians over frames of the per-frame least of the passes (load: PNG decoding, or waiting for the "
          "prefetched image; back/kf per keyframe; mean: whole ms per frame, mean). RTF run = sensor s / "
          "wall s of the best whole run; RTF cpu = sensor s / process CPU s. Targets: front <= 4 ms, RTF >= 10x "
          "on one core; OpenVINS ~4x.")


def accuracy(args) -> None:
    cases = [("standstill-start", 0), ("standstill-start", 1), ("standstill-start", 2), ("euroc-like", 0),
             ("euroc-like", 2), ("figure-eight", 0)]
    print(f"{'scenario':18s} {'seed':>4s} {'init':>10s} {'posed':>9s} {'ATE images [cm]':>15s} {'ATE tracks [cm]':>15s}")
    with tempfile.TemporaryDirectory(prefix="bench-pipeline-acc-") as tmp:
        for name, seed in cases:
            s = scenario(name, seed, args.seconds)
            data = write_rendered_euroc(s, os.path.join(tmp, f"{name}-{seed}"))
            out = os.path.join(tmp, f"{name}-{seed}-run")
            _, summ = run_dataset(data, out)
            try:
                a_img = ate(load_trajectory(os.path.join(out, "trajectory.txt")), load_trajectory(summ["groundtruth"]))
                img = f"{a_img.rmse * 100:15.2f}"
            except Exception as e:  # noqa: BLE001 - report and continue the table
                img = f"{'failed: ' + type(e).__name__:>15s}"
            ds = simulate(s)
            p = Pipeline(ds.imu, ds.calibration, ds.calibration.imu)
            r = p.run(track_source(ds.tracks, PipelineConfig().input.keyframe_every))
            est = _gt([f.t_ns for f in r.frames], smoothed_states(r, p.imu, ds.calibration.imu))
            a_tr = ate(est, ds.ground_truth)
            init = summ["segments"][0]["method"] if summ["segments"] else "none"
            posed = f"{summ['frames']['posed']}/{summ['frames']['processed']}"
            print(f"{name:18s} {seed:4d} {init:>10s} {posed:>9s} {img} {a_tr.rmse * 100:15.2f}", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=None, help="sequence length (default 12 s; 15 s for --accuracy)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--passes", type=int, default=3)
    ap.add_argument("--accuracy", action="store_true", help="the ATE table instead of the speed table")
    args = ap.parse_args()
    if args.accuracy:
        args.seconds = args.seconds or 15.0
        accuracy(args)
    else:
        args.seconds = args.seconds or 12.0
        speed(args)


if __name__ == "__main__":
    main()
