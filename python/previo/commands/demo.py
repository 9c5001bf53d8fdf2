"""`previo demo`: renders a short EuRoC-like sequence (previo.sim standstill-start scenario, textured room,
EuRoC cam0 and ADIS16448 IMU), runs the pipeline on its images, evaluates against the simulator's ground
truth and writes the HTML report; prints where everything is.

OUT (default ./previo-demo) keeps what the report needs: run/ (the run directory and report.html) and
groundtruth.csv. The rendered images (~140 MB for 20 s) are deleted after the run unless --keep-images,
which keeps them in OUT/<scenario>-seed<N>/ and reuses them on the next identical demo (docs/pipeline.md)."""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time

MARKER = "demo.json"


def _size_mb(path: str) -> float:
    return sum(os.path.getsize(os.path.join(d, f)) for d, _, files in os.walk(path) for f in files) / 1e6


def _check_out(out: str) -> None:
    if os.path.exists(out) and not os.path.isdir(out):
        raise ValueError(f"--out {out} is a file, not a directory: give a directory for the demo")
    if os.path.isdir(out) and os.listdir(out) and not os.path.exists(os.path.join(out, MARKER)):
        raise ValueError(f"--out {out} exists and is not a previo demo directory: give another --out")


def _render(out: str, params: dict, quiet: bool) -> tuple[str, bool]:
    """(dataset folder, whether it was rendered now): OUT/<scenario>-seed<N>, reused when kept before."""
    from previo.sim.render_dataset import write_rendered_euroc
    from previo.sim.scenarios import scenario

    data = os.path.join(out, f"{params['scenario']}-seed{params['seed']}")
    marker = os.path.join(out, MARKER)
    if os.path.exists(marker) and os.path.isdir(os.path.join(data, "mav0")):
        with open(marker, encoding="utf-8") as f:
            if json.load(f) == {**params, "images_kept": True}:
                print(f"demo: reusing the rendered sequence kept in {data}")
                return data, False
    shutil.rmtree(data, ignore_errors=True)
    s = scenario(params["scenario"], params["seed"], params["duration"])
    bar = None
    if not quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(s.camera_stamps), unit="frame", desc="render", leave=False)
    print(f"demo: rendering {params['duration']:g} s of '{params['scenario']}' (seed {params['seed']}, "
          f"{len(s.camera_stamps)} frames 752x480) to {data}")
    write_rendered_euroc(s, data, progress=(lambda i, n: bar.update(1)) if bar is not None else None)
    if bar is not None:
        bar.close()
    return data, True


def run(args: argparse.Namespace) -> int:
    from previo.eval import ate, load_trajectory
    from previo.eval.report import write_report
    from previo.pipeline import load_config, run_dataset
    from previo.pipeline.output import check_run_dir, replace_run_dir
    from previo.pipeline.session import open_input

    start = time.perf_counter()
    out = os.path.abspath(args.out)
    _check_out(out)
    run_dir = os.path.join(out, "run")
    previous = check_run_dir(run_dir)
    config = load_config(args.config)
    print(f"demo: writing to {out} (the run directory and its report in {run_dir})")
    os.makedirs(out, exist_ok=True)
    params = {"scenario": args.scenario, "seed": args.seed, "duration": args.duration}
    data, rendered = _render(out, params, args.quiet)
    with open(os.path.join(out, MARKER), "w", encoding="utf-8") as f:
        json.dump({**params, "images_kept": bool(args.keep_images or not rendered)}, f)
    if rendered:
        print("demo: the rendered images are " + ("kept for the next demo" if args.keep_images else
                                                  "deleted after the run (--keep-images keeps them)"))
    try:
        t_render = time.perf_counter() - start
        gt = os.path.join(out, "groundtruth.csv")
        shutil.copyfile(os.path.join(data, "mav0", "state_groundtruth_estimate0", "data.csv"), gt)
        replace_run_dir(run_dir, previous)
        result, summary = run_dataset(open_input(data, groundtruth=gt), run_dir, config,
                                      progress=not args.quiet and sys.stderr.isatty(),
                                      echo=None if args.quiet else print)
        t_run = time.perf_counter() - start - t_render
    finally:
        if rendered and not args.keep_images:
            size = _size_mb(data)
            shutil.rmtree(data, ignore_errors=True)
            print(f"demo: deleted the rendered sequence ({size:.0f} MB) from {data}")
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
    print(f"demo: {out} holds {_size_mb(out):.1f} MB")
    print(f"report: {report}")
    if result.stopped:
        print(f"previo demo: the run stopped early: {result.stopped}", file=sys.stderr)
        return 1
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="previo-demo", help="output directory: run/ with the report, and the ground "
                   "truth (default: %(default)s)")
    p.add_argument("--keep-images", action="store_true", help="keep the rendered sequence (~140 MB for 20 s) in "
                   "OUT and reuse it next time (default: deleted after the run)")
    p.add_argument("--scenario", default="standstill-start", help="previo.sim scenario (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="scenario seed (default: %(default)s)")
    p.add_argument("--duration", type=float, default=20.0, help="sequence length [s] (default: %(default)s)")
    p.add_argument("--config", help="pipeline YAML config (docs/pipeline.md)")
    p.add_argument("--quiet", action="store_true", help="no log lines and no progress bars")
    p.set_defaults(func=run)
