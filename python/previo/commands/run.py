"""`previo run DATASET --out DIR`: the VIO pipeline on an EuRoC folder, a ROS bag or a feature-track file
(docs/pipeline.md); writes the run directory that `previo eval` and `previo report` read."""

from __future__ import annotations

import argparse
import sys

from previo.pipeline import load_config, run_dataset
from previo.pipeline.output import check_run_dir, replace_run_dir
from previo.pipeline.session import open_input


def run(args: argparse.Namespace) -> int:
    previous = check_run_dir(args.out)  # before any work; the old run is removed once the inputs opened
    config = load_config(args.config)
    if args.smoother is not None:
        config.backend.smoother = args.smoother
    progress = not args.quiet and sys.stderr.isatty()
    dataset = open_input(args.dataset, args.imu_yaml, args.calib, args.groundtruth, progress)
    if previous and not args.quiet:
        print(f"replacing the previous run in {args.out}")
    replace_run_dir(args.out, previous)
    result, summary = run_dataset(dataset, args.out, config,
                                  progress=progress,
                                  echo=None if args.quiet else print)
    c = summary["frames"]
    print(f"{c['posed']} of {c['processed']} frames posed, {summary['keyframes']} keyframes, "
          f"{summary['reinitializations']} re-initialization(s), {summary['imu_only_frames']} IMU-only frames; "
          f"{result.realtime_factor:.1f}x real time")
    if args.timing:
        t = summary["timing"]
        fmt = lambda v: "-" if v is None else f"{v:.2f}"
        print(f"{'stage':24s} {'median [ms]':>11s}")
        for name, key in (("image load / frame", "load_ms_per_frame"), ("front-end / frame", "frontend_ms_per_frame"),
                          ("back-end / keyframe", "backend_ms_per_keyframe"),
                          ("refinement / other frame", "refine_ms_per_frame"), ("whole / frame", "total_ms_per_frame")):
            print(f"{name:24s} {fmt(t[key]):>11s}")
        print(f"{'online update / frame':24s} {fmt(t['online_update_ms_median']):>11s} (p95 "
              f"{fmt(t['online_update_ms_p95'])})")
    print(f"run directory: {args.out}")
    for e in summary["events"]:
        if e["kind"] == "stream_spans":
            print(f"previo run: warning: {e['message']}", file=sys.stderr)
    if result.stopped:
        print(f"previo run: stopped early: {result.stopped} (estimates up to then are written)", file=sys.stderr)
        return 1
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dataset", help="EuRoC ASL folder, ROS 1 .bag / ROS 2 folder, or a feature-track csv")
    p.add_argument("--out", required=True, help="output run directory: created, or a previous run's directory, which is replaced whole (any other non-empty directory or a file is refused)")
    p.add_argument("--config", help="YAML config (sections frontend, input, backend, init, tracking; docs/pipeline.md)")
    p.add_argument("--imu-yaml", help="IMU noise (Kalibr / EuRoC imu sensor.yaml); default: the dataset's, "
                   "else the EuRoC ADIS16448 values")
    p.add_argument("--calib", help="camera sensor.yaml or Kalibr camchain.yaml (needed for ROS bags)")
    p.add_argument("--groundtruth", help="reference trajectory recorded in run.json for `previo report` "
                   "(default: the EuRoC folder's state_groundtruth_estimate0)")
    p.add_argument("--smoother", choices=("fixed-lag", "full"),
                   help="the back-end (config key backend.smoother, default fixed-lag): the fixed-lag window, or "
                        "incremental smoothing over the whole run (trajectory.txt its final estimate, "
                        "trajectory_causal.txt the online one; docs/pipeline.md)")
    p.add_argument("--timing", action="store_true", help="print per-stage median timings")
    p.add_argument("--quiet", action="store_true", help="no log lines and no progress bar")
    p.set_defaults(func=run)
