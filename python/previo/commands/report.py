"""`previo report DIR`: HTML page and PNG plots for a `previo run` output directory, or for a `previo batch`
directory (told apart by its batch.json)."""

from __future__ import annotations

import argparse

from previo.eval.metrics import ALIGNMENTS
from previo.eval.report import write_report


def run(args: argparse.Namespace) -> int:
    from previo.batch.results import is_batch_dir

    if is_batch_dir(args.dir):
        from previo.batch.report import write_batch_report

        if args.groundtruth:
            raise ValueError(f"{args.dir} is a batch directory: each task is evaluated against its dataset's "
                             "ground truth (--groundtruth is for a run directory)")
        path = write_batch_report(args.dir)
    else:
        path = write_report(args.dir, groundtruth=args.groundtruth, align=args.align)
    print(f"report: {path}")
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", help="output directory of `previo run` or of `previo batch`")
    p.add_argument("--groundtruth", help="reference trajectory (default: the one named in DIR/run.json)")
    p.add_argument("--align", choices=ALIGNMENTS, default="se3", help="alignment for the error plot (default: %(default)s)")
    p.set_defaults(func=run)
