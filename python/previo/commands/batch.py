"""`previo batch SPEC.yaml --out DIR` or `previo batch DATASET... --set KEY=V1,V2 --out DIR`: many runs and
their evaluations at once, on Ray or a local process pool (docs/batch.md)."""

from __future__ import annotations

import argparse
import os
import sys


def run(args: argparse.Namespace) -> int:
    from previo.batch import load_spec, run_batch, spec_from_args
    from previo.batch.results import collect
    from previo.batch.status import TaskStatus
    from previo.batch.summary import summary_table

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be at least 1, got {args.workers}")
    specs = [d for d in args.datasets if d.endswith((".yaml", ".yml"))]  # no dataset is a YAML file
    if specs and len(args.datasets) > 1:
        raise ValueError(f"give one spec ({specs[0]}) or datasets, not both")
    first = args.datasets[0]
    if specs:
        if args.set or args.config or args.seeds or args.duration is not None or args.repeats != 1:
            raise ValueError(f"{first} is a spec: put --set/--config/--seeds/--duration/--repeats in it")
        spec = load_spec(first)
    else:
        spec = spec_from_args(args.datasets, args.set, args.config, args.repeats, args.seeds, args.duration)
    say = (lambda s: None) if args.quiet else (lambda s: print(s, file=sys.stderr))
    try:
        c = run_batch(spec, args.out, args.executor, args.address, args.workers,
                      progress=not args.quiet and sys.stderr.isatty(), say=say)
    except KeyboardInterrupt:
        print(f"previo batch: interrupted; finished tasks are kept in {args.out}: the same command goes on "
              "with the rest", file=sys.stderr)
        return 130
    rows = collect(args.out)[1]
    if not args.quiet:
        print(summary_table(rows))
    n = {s.value: sum(r["status"] == s for r in rows) for s in (TaskStatus.OK, TaskStatus.STOPPED, TaskStatus.FAILED)}
    print(f"{c['tasks']} tasks: {n['ok']} ok, {n['stopped']} stopped early, {n['failed']} failed "
          f"({c['tasks'] - c['skipped']} run now in {c['wall_s']:.1f} s, {c['skipped']} finished before); "
          f"results: {os.path.join(args.out, 'results.csv')} (`previo report {args.out}` for the page)")
    return 1 if n["failed"] else 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("datasets", nargs="+", metavar="SPEC|DATASET",
                   help="a batch spec (.yaml), or datasets: paths as `previo run` takes, sim:SCENARIO for a "
                   "simulated one")
    p.add_argument("--out", required=True, help="batch directory (created; a rerun skips finished tasks)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=V1,V2",
                   help="grid over a config key (section.key of docs/pipeline.md), repeatable")
    p.add_argument("--config", help="base YAML config for every task")
    p.add_argument("--repeats", type=int, default=1, help="runs per dataset and setting (default: %(default)s)")
    p.add_argument("--seeds", help="seeds of the sim: datasets, 'A-B' or 'A,B,C' (default: 0)")
    p.add_argument("--duration", type=float, help="seconds of the sim: datasets (default: the scenario's)")
    p.add_argument("--executor", choices=["auto", "ray", "pool"], default="auto",
                   help="auto: Ray when installed, else a local process pool (default: %(default)s)")
    p.add_argument("--address", help="an existing Ray cluster: auto or ray://HOST:PORT (default: a local "
                   "instance for the batch)")
    p.add_argument("--workers", type=int, help="workers of a local instance or pool (default: one per core)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, messages or table")
    p.set_defaults(func=run)
