"""`previo bench [NAME] [--dir BENCH] [-- ARGS]`: run the benchmarks of a previo checkout's bench/ folder
(printed tables, medians, ratios). bench/ is looked for in --dir, else in the current directory and its
parents (an installed package carries no bench/: run it from the checkout)."""

from __future__ import annotations

import argparse
import pathlib
import runpy
import sys


def _is_bench(path: pathlib.Path) -> bool:
    return path.is_dir() and any(path.glob("bench_*.py"))


def find_bench_dir(given: str | None = None, cwd: pathlib.Path | None = None) -> pathlib.Path:
    """The bench/ folder to run (see the module docstring)."""
    if given is not None:
        path = pathlib.Path(given)
        for cand in (path, path / "bench"):
            if _is_bench(cand):
                return cand
        raise FileNotFoundError(f"--dir {given}: no bench_*.py there nor in {path / 'bench'}")
    cwd = (cwd or pathlib.Path.cwd()).resolve()
    for parent in (cwd, *cwd.parents):
        for cand in (parent / "bench", parent) if parent == cwd else (parent / "bench",):
            if _is_bench(cand):
                return cand
    raise FileNotFoundError(f"no bench/ folder with bench_*.py in {cwd} or its parents: run `previo bench` from "
                            "a previo checkout, or give --dir PATH/TO/bench")


def run(args: argparse.Namespace) -> int:
    bench = find_bench_dir(args.dir)
    scripts = sorted(bench.glob("bench_*.py"))
    if args.name:
        scripts = [s for s in scripts if args.name in s.stem]
        if not scripts:
            raise ValueError(f"no benchmark matches '{args.name}' in {bench} (there: "
                             f"{', '.join(s.stem[6:] for s in sorted(bench.glob('bench_*.py')))})")
    extra = args.args
    sys.path.insert(0, str(bench))  # a benchmark imports its siblings, as when run as a script
    for script in scripts:
        print(f"== {script}" + (f" {' '.join(extra)}" if extra else ""), flush=True)
        sys.argv = [str(script), *extra]
        runpy.run_path(str(script), run_name="__main__")
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", help="substring of a bench/bench_*.py name (default: all)")
    p.add_argument("--dir", help="the bench/ folder, or a checkout holding it (default: found from the current "
                   "directory up)")
    p.add_argument("args", nargs="*", help="after --: arguments passed to the benchmark script")
    p.set_defaults(func=run)
