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
    segments = rpe(est, ref, max_diff=args.max_diff)
    if segments:
        print(f"{'RPE segment [m]':>16s} {'n':>6s} {'mean [m]':>9s} {'median [m]':>10s} {'drift [%]':>9s}")
        for s in segments:
            print(f"{s.length:16.2f} {s.n:6d} {s.mean:9.4f} {s.median:10.4f} {s.percent:9.2f}")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(metrics_dict(a, segments, window), indent=2))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("eval", help="ATE and RPE of an estimate against ground truth")
    p.add_argument("estimate", help="TUM trajectory (t x y z qx qy qz qw) or EuRoC-style csv")
    p.add_argument("groundtruth", help="TUM file or EuRoC ground-truth csv")
    p.add_argument("--align", choices=ALIGNMENTS, default="se3", help="alignment before ATE (default: %(default)s)")
    p.add_argument("--window", nargs=2, type=float, metavar=("START", "END"),
                   help="evaluate only START..END seconds after the ground truth's first stamp")
    p.add_argument("--max-diff", type=float, default=0.01, help="association tolerance [s] (default: %(default)s)")
    p.add_argument("--json", help="also write the numbers to this JSON file")
    p.set_defaults(func=run)
