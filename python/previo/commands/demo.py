"""`previo demo`: renders a short EuRoC-like sequence (previo.sim standstill-start scenario, textured room,
EuRoC cam0 and ADIS16448 IMU), runs the pipeline on its images, evaluates against the simulator's ground
truth and writes the HTML report; prints where the report is."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

from previo.eval import ate, load_trajectory
from previo.eval.report import write_report
from previo.pipeline import run_dataset

MARKER = "demo.json"


def _render(out: str, name: str, seed: int, duration: float, quiet: bool) -> str:
    """Renders (or reuses, when the same demo was rendered before) OUT/data/mav0."""
    from previo.sim.render_dataset import write_rendered_euroc
    from previo.sim.scenarios import scenario

    params = {"scenario": name, "seed": seed, "duration": duration}
    data = os.path.join(out, f"{name}-seed{seed}")
    marker = os.path.join(out, MARKER)
    if os.path.exists(marker) and os.path.isdir(os.path.join(data, "mav0")):
        with open(marker, encoding="utf-8") as f:
            if json.load(f) == params:
                print(f"demo: reusing the rendered sequence in {data}")
                return data
    if os.path.isdir(out) and os.listdir(out) and not os.path.exists(marker):
        raise ValueError(f"{out} exists and is not a previo demo directory: give another --out")
    s = scenario(name, seed, duration)
    bar = None
    if not quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(s.camera_stamps), unit="frame", desc="render", leave=False)
    print(f"demo: rendering {duration:g} s of '{name}' (seed {seed}, {len(s.camera_stamps)} frames 752x480) to {data}")
    write_rendered_euroc(s, data, progress=(lambda i, n: bar.update(1)) if bar is not None else None)
    if bar is not None:
        bar.close()
    with open(marker, "w", encoding="utf-8") as f:
        json.dump(params, f)
    return data


def run(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    os.makedirs(args.out, exist_ok=True)
    data = _render(args.out, args.scenario, args.seed, args.duration, args.quiet)
    t_render = time.perf_counter() - start
    run_dir = os.path.join(args.out, "run")
    result, summary = run_dataset(data, run_dir, args.config, progress=not args.quiet and sys.stderr.isatty(),
                                  echo=None if args.quiet else print)
    t_run = time.perf_counter() - start - t_render
    gt = summary["groundtruth"]
    try:
        a = ate(load_trajectory(os.path.join(run_dir, "trajectory.txt")), load_trajectory(gt))
        print(f"demo: {a.summary()} against the rendered sequence's ground truth")
    except Exception as e:  # noqa: BLE001 - evo raises its own types (e.g. no motion to align on)
        print(f"demo: no ATE ({type(e).__name__}: {e})")
    report = write_report(run_dir)
    t = summary["timing"]
    print(f"demo: render {t_render:.1f} s, run {t_run:.1f} s ({result.realtime_factor:.1f}x real time; front-end "
          f"{t['frontend_ms_per_frame'] or float('nan'):.2f} ms/frame, back-end "
          f"{t['backend_ms_per_keyframe'] or float('nan'):.2f} ms/keyframe), total {time.perf_counter() - start:.1f} s")
    print(f"report: {os.path.abspath(report)}")
    if result.stopped:
        print(f"previo demo: the run stopped early: {result.stopped}", file=sys.stderr)
        return 1
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="previo-demo", help="output directory (default: %(default)s)")
    p.add_argument("--scenario", default="standstill-start", help="previo.sim scenario (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="scenario seed (default: %(default)s)")
    p.add_argument("--duration", type=float, default=20.0, help="sequence length [s] (default: %(default)s)")
    p.add_argument("--config", help="pipeline YAML config (docs/pipeline.md)")
    p.add_argument("--quiet", action="store_true", help="no log lines and no progress bars")
    p.set_defaults(func=run)
