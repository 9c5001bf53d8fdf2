"""`previo eval ESTIMATE GROUNDTRUTH`: ATE and RPE of a trajectory (evo underneath)."""

from __future__ import annotations

import argparse
import json
import pathlib

from previo.eval import ate, load_trajectory, rpe
from previo.eval.metrics import ALIGNMENTS, metrics_dict


def run(args: argparse.Namespace) -> int:
    est, ref = load_trajectory(args.estimate), load_trajectory(args.groundtruth)
    window = tuple(args.window) if args.window else None
    a = ate(est, ref, align=args.align, window=window, max_diff=args.max_diff)
    print(a.summary() + (f" over {window[0]:g}-{window[1]:g} s" if window else ""))
    segments = rpe(est, ref, max_diff=args.max_diff, window=window, align=args.align)
    if segments:
        where = f" over {window[0]:g}-{window[1]:g} s" if window else ""
        how = ("after the sim3 scale" if args.align == "sim3" else
               f"--align {args.align} does not change it: relative poses are unchanged by a rigid motion")
        print(f"\nRPE{where} ({how})\n  d: ground-truth path length between the two poses of a pair (+- 10 %); "
              "error: translation of (gt_i^-1 gt_j)^-1 (est_i^-1 est_j)")
        print(f"{'d [m]':>8s} {'pairs':>6s} {'mean [m]':>9s} {'median [m]':>10s} {'rmse [m]':>9s} {'mean/d [%]':>10s}")
        for s in segments:
            print(f"{s.length:8.2f} {s.n:6d} {s.mean:9.4f} {s.median:10.4f} {s.rmse:9.4f} {s.percent:10.2f}")
    else:
        print("RPE: no segment fits the (windowed) trajectory")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(metrics_dict(a, segments, window, args.align), indent=2))
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("estimate", help="TUM trajectory (t x y z qx qy qz qw) or EuRoC-style csv")
    p.add_argument("groundtruth", help="TUM file or EuRoC ground-truth csv")
    p.add_argument("--align", choices=ALIGNMENTS, default="se3", help="alignment before ATE; for RPE only sim3's scale matters (default: %(default)s)")
    p.add_argument("--window", nargs=2, type=float, metavar=("START", "END"),
                   help="evaluate ATE and RPE only START..END seconds after the ground truth's first stamp")
    p.add_argument("--max-diff", type=float, default=0.01, help="association tolerance [s] (default: %(default)s)")
    p.add_argument("--json", help="also write the numbers to this JSON file")
    p.set_defaults(func=run)
