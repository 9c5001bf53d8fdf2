"""`previo reproduce NAME`: rerun one of the seed papers' experiments (previo/experiments/)."""

from __future__ import annotations

import argparse
import importlib

from previo.experiments import EXPERIMENTS


def add_arguments(p: argparse.ArgumentParser) -> None:
    names = p.add_subparsers(dest="experiment", metavar="EXPERIMENT", required=True)
    for name, module in EXPERIMENTS.items():
        mod = importlib.import_module(module)
        q = names.add_parser(name, help=(mod.__doc__ or "").strip().splitlines()[0])
        q.add_argument("--out", default=f"out/{name}", help="folder for the table and plots (default: %(default)s)")
        q.add_argument("--seed", type=int, default=0, help="random seed (default: %(default)s)")
        mod.add_arguments(q)
        q.set_defaults(func=mod.run)
