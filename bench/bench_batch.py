"""Throughput of `previo batch` (docs/batch.md): tasks per minute with 1 and 2 workers, on Ray (a local
instance started by the batch) and in the local process pool, against the same tasks as bare `previo run`
commands one after another.

    python bench/bench_batch.py [--tasks 8] [--duration 10] [--executors ray pool]

The tasks: `--tasks` runs on simulated euroc-like feature tracks (`--duration` s each, seeds 0 and 1,
backend.window swept over 10, 15, 20, ...), simulated once beforehand (not timed). Each batch runs into a
fresh directory through the command line (`previo batch SPEC --out DIR --workers N`), so its time holds
everything a user waits for: Python start-up, the Ray instance's start-up (or the pool's), the workers'
imports, the runs, their evaluation and the results table. The bare baseline is `previo run DATA --out DIR
--quiet` per task, one after another (no evaluation). Overhead per task = batch time with 1 worker per task
minus the bare command's time per task; the start-up of the batch is the batch time minus the tasks'
own wall time (task_wall_s summed over the tasks, divided by the workers).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import yaml

CLI = [sys.executable, "-c", "import sys; from previo.cli import main; sys.exit(main())"]


def timed(cmd: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=8)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--executors", nargs="+", default=["ray", "pool"], choices=["ray", "pool"])
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="bench_batch_")
    data = []
    for seed in (0, 1):
        path = os.path.join(tmp, f"euroc-like-s{seed}")
        subprocess.run(CLI + ["sim", "euroc-like", "--seed", str(seed), "--duration", str(args.duration), "--out",
                              path, "--quiet"], check=True, stdout=subprocess.DEVNULL)
        data.append(path)
    windows = [10 + 5 * k for k in range((args.tasks + 1) // 2)]
    spec = os.path.join(tmp, "spec.yaml")
    with open(spec, "w") as f:
        yaml.safe_dump({"datasets": data, "grid": {"backend.window": windows}}, f)
    tasks = [(d, w) for d in data for w in windows][: args.tasks]
    print(f"{len(tasks)} tasks: {args.duration:g} s euroc-like tracks x backend.window {windows}; "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start")

    bare = []
    for i, (d, w) in enumerate(tasks):
        cfg = os.path.join(tmp, f"w{w}.yaml")
        with open(cfg, "w") as f:
            yaml.safe_dump({"backend": {"window": w}}, f)
        bare.append(timed(CLI + ["run", d, "--out", os.path.join(tmp, f"bare{i}"), "--config", cfg, "--quiet"]))
    rows = [("bare `previo run`, one after another", 1, sum(bare), None)]
    per_bare = sum(bare) / len(tasks)
    inner = {}
    for ex in args.executors:
        for workers in (1, 2):
            out = os.path.join(tmp, f"{ex}{workers}")
            wall = timed(CLI + ["batch", spec, "--out", out, "--workers", str(workers), "--executor", ex, "--quiet"])
            with open(os.path.join(out, "results.json")) as f:
                recs = json.load(f)["tasks"]
            assert all(r["status"] == "ok" for r in recs), [r.get("error") for r in recs]
            busy = sum(r["task_wall_s"] for r in recs) / workers
            rows.append((f"`previo batch`, {ex}", workers, wall, wall - busy))
            inner[f"{ex}, {workers} worker(s)"] = statistics.median(r["task_wall_s"] - r["run"]["wall_s"] for r in recs)
    print("\n| runner | workers | wall [s] | tasks / min | s / task | vs bare | start-up [s] |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, workers, wall, startup in rows:
        per = wall / len(tasks)
        print(f"| {name} | {workers} | {wall:.1f} | {60 / per:.1f} | {per:.2f} | {per_bare / per:.2f}x | "
              f"{'-' if startup is None else f'{startup:.1f}'} |")
    print(f"\nbare `previo run`: median {statistics.median(bare):.2f} s per command "
          f"(min {min(bare):.2f}, max {max(bare):.2f})")
    for name, workers, wall, _ in rows[1:]:
        if workers == 1:
            print(f"overhead per task, {name}: {wall / len(tasks) - per_bare:+.2f} s against a bare `previo run`")
    for name, v in inner.items():
        print(f"inside a task ({name}): median {v:.2f} s beyond the pipeline loop (dataset reading, output, "
              "evaluation of both trajectories)")
    print(f"load average {os.getloadavg()[0]:.1f} at the end; data and runs in {tmp}")


if __name__ == "__main__":
    main()
