"""Long-run benchmark (docs/pipeline.md, Data flow): `previo run` on a long recording as a subprocess, its
time to the first pose (the log's `initialized` line, from the process start), its wall time and its peak
resident memory (getrusage of the child: ru_maxrss).

Make the hour-long recording first: previo sim long-run --out long --quiet   (EuRoC folder with tracks0/)

Run: python bench/long_run.py long [--config F]   (PYTHONPATH selects the previo that runs)
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time


def measure(dataset: str, config: str | None = None) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-c", "import sys; from previo.cli import main; sys.exit(main())", "run", dataset,
               "--out", os.path.join(tmp, "run")] + (["--config", config] if config else [])
        start = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
        first, last = None, ""
        for line in proc.stdout:
            if first is None and "initialized" in line:
                first = time.perf_counter() - start
            last = line.strip() or last
        code = proc.wait()
        wall = time.perf_counter() - start
    peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # kB on Linux
    return {"exit": code, "first_pose_s": first, "wall_s": wall, "peak_mb": peak_mb, "last": last}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset")
    ap.add_argument("--config")
    args = ap.parse_args()
    r = measure(args.dataset, args.config)
    first = "-" if r["first_pose_s"] is None else f"{r['first_pose_s']:.1f}"
    print(f"{'dataset':30s} {'first pose [s]':>14s} {'wall [s]':>9s} {'peak RSS [MB]':>13s} {'exit':>4s}")
    print(f"{os.path.basename(os.path.abspath(args.dataset)):30s} {first:>14s} {r['wall_s']:9.1f} {r['peak_mb']:13.0f} "
          f"{r['exit']:4d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
