"""Liu Table 1: naive full-rate VIN vs Euler-angle and manifold preintegration, time and error.

Protocol (Liu section 4.1, docs/liu.md): one simulated sequence (previo.sim euroc-like room flight,
EuRoC IMU noise at 200 Hz, cam0 with 1 px noise, no outliers) with N image frames and K IMU samples per
frame; the three estimators get the same data, the same prior on the first pose, the same initial values
(dead reckoning of all samples from the first true pose and velocity, with the true initial biases by
default: a calibrated IMU) and the same solver (Levenberg-Marquardt, landmarks as variables eliminated by
the Schur complement). Total time = preintegration + problem construction + solve, median of --repeats
runs; dX = RMS over the frames of the stacked [rotation rad, position m, velocity m/s] error; the ratio is
naive / manifold time measured in the same process. The paper's numbers (MATLAB, units of dX not stated):
1644.2 vs 17.1 (time) and 4.76 vs 17.6 (dX) at 10 frames; naive "NIL" at 150 frames, preintegration 171.4
and 11.3. --rgbd gives every feature a measured depth (Liu's (u, v, d) model, eqs. 3-6, the report's own
setting) with noise --depth-sigma; otherwise the features are monocular (u, v).
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

from previo.liu import METHODS, make_sequence, solve_one_off
from previo.liu.estimators import solver_options


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--frames", default="10,150", help="numbers of image frames, comma separated (default: %(default)s)")
    p.add_argument("--samples-per-frame", type=int, default=10, help="IMU samples per frame K (default: %(default)s)")
    p.add_argument("--repeats", type=int, default=5, help="timing repeats for sequences up to 20 frames (default: %(default)s)")
    p.add_argument("--init-biases", choices=("truth", "zero"), default="truth",
                   help="biases of the dead-reckoning initialization (default: %(default)s)")
    p.add_argument("--dense", action="store_true",
                   help="factor the reduced system densely for every method (the paper's cost model; naive needs "
                        "(15 K N)^2 doubles)")
    p.add_argument("--rgbd", action="store_true", help="RGB-D (u, v, d) features, as Liu's setting (default: monocular)")
    p.add_argument("--depth-sigma", type=float, default=0.01, help="depth noise std with --rgbd [m] (default: %(default)s)")
    p.add_argument("--no-naive-above", type=int, default=None,
                   help="skip the naive VIN for more frames than this (default: always run it)")


def run_table(frames: list[int], K: int, seed: int, repeats: int, init_biases: str, naive_max: int | None,
              log=print, dense: bool = False, rgbd: bool = False, depth_sigma: float = 0.01) -> list[dict]:
    rows = []
    for n in frames:
        seq = make_sequence(n, K, seed=seed, rgbd=rgbd, depth_sigma=depth_sigma)
        reps = repeats if n <= 20 else 1
        for method in METHODS:
            if method == "naive" and naive_max is not None and n > naive_max:
                rows.append({"frames": n, "method": method, "skipped": True})
                continue
            runs = [solve_one_off(seq, method, solver_options(dense), init_biases=init_biases) for _ in range(reps)]
            e = runs[0]
            rows.append(dict(frames=n, method=method, skipped=False, time=float(np.median([r.total_time_s for r in runs])),
                             solve=float(np.median([r.solve_time_s for r in runs])), iterations=e.reports[0].iterations,
                             status=str(e.reports[0].status).split(".")[-1], states=e.num_states, rss=e.peak_rss_mb,
                             **e.errors))
            log(f"  {n} frames, {method}: {rows[-1]['time']:.3f} s, dX {e.errors['dX']:.4g}", flush=True)
    return rows


def format_table(rows: list[dict], K: int) -> str:
    lines = [(f"{'frames':>6} {'method':>9} {'total [s]':>10} {'solve [s]':>10} {'iters':>5} {'status':>15} "
             f"{'states':>6} {'dX':>9} {'pos [m]':>9} {'rot [deg]':>9} {'vel [m/s]':>9} {'peak RSS [MB]':>13}")]
    for r in rows:
        if r["skipped"]:
            lines.append(f"{r['frames']:>6} {r['method']:>9} {'skipped':>10}")
            continue
        lines.append(f"{r['frames']:>6} {r['method']:>9} {r['time']:>10.4f} {r['solve']:>10.4f} {r['iterations']:>5} "
                     f"{r['status']:>15} {r['states']:>6} {r['dX']:>9.4g} {r['position']:>9.4g} "
                     f"{np.degrees(r['rotation']):>9.4g} {r['velocity']:>9.4g} {r['rss']:>13.0f}")
    for n in sorted({r["frames"] for r in rows}):
        by = {r["method"]: r for r in rows if r["frames"] == n and not r["skipped"]}
        if "naive" in by and "manifold" in by:
            lines.append(f"{n} frames: naive / manifold time = {by['naive']['time'] / by['manifold']['time']:.1f}x, "
                         f"naive / euler = {by['naive']['time'] / by['euler']['time']:.1f}x; dX manifold / naive = "
                         f"{by['manifold']['dX'] / by['naive']['dX']:.3f}, euler / naive = {by['euler']['dX'] / by['naive']['dX']:.3f}")
    lines.append(f"(K = {K} IMU samples per frame; peak RSS is the process's peak so far, methods run in the order shown)")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    frames = [int(x) for x in args.frames.split(",")]
    if any(n < 2 for n in frames):
        raise SystemExit("--frames: every number of frames must be >= 2")
    if args.rgbd and not args.depth_sigma > 0:
        raise SystemExit("--depth-sigma must be > 0")
    features = f"RGB-D (u, v, d) features, depth sigma {args.depth_sigma} m" if args.rgbd else "monocular (u, v) features"
    print(f"Liu Table 1: seed {args.seed}, K = {args.samples_per_frame}, init biases = {args.init_biases}, "
          f"{'dense' if args.dense else 'sparse'} reduced system, {features}")
    rows = run_table(frames, args.samples_per_frame, args.seed, args.repeats, args.init_biases, args.no_naive_above,
                     dense=args.dense, rgbd=args.rgbd, depth_sigma=args.depth_sigma)
    text = format_table(rows, args.samples_per_frame)
    print(text)
    (out / "liu_table1.txt").write_text(text + "\n")
    print(f"wrote {out / 'liu_table1.txt'}")
    return 0
