"""`previo bench [NAME]`: run the benchmarks of bench/ (printed tables, medians, ratios)."""

from __future__ import annotations

import argparse
import pathlib
import runpy
import sys


def _bench_dir() -> pathlib.Path:
    here = pathlib.Path(__file__).resolve()
    for parent in here.parents:
        if (parent / "bench").is_dir() and (parent / "pyproject.toml").exists():
            return parent / "bench"
    raise FileNotFoundError("bench/ not found: `previo bench` runs from a source checkout of previo")


def run(args: argparse.Namespace) -> int:
    bench = _bench_dir()
    scripts = sorted(bench.glob("bench_*.py"))
    if args.name:
        scripts = [s for s in scripts if args.name in s.stem]
        if not scripts:
            raise ValueError(f"no benchmark matches '{args.name}' in {bench}")
    for script in scripts:
        print(f"== {script.name}")
        sys.argv = [str(script)]
        runpy.run_path(str(script), run_name="__main__")
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", help="substring of a bench/bench_*.py name (default: all)")
    p.set_defaults(func=run)
