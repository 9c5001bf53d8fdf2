"""Where the CPU of a whole `previo run` goes, per part, against the budget of 10x real time on one core.

    python bench/run_budget.py [--passes 3] [DATASET]   (default: the EuRoC-texture figure-eight that
                                                         bench_pipeline.py --reobserve renders and caches)

Each pass is a fresh `previo run` process (input.prefetch off, so that every part runs on the main thread;
OpenCV on one thread as always), re-observation off and on alternately. Inside it the CPU time of the
main thread is summed per part: PNG decoding (Frames.image), front-end (Frontend.process), back-end
(KeyframeLoop.add_keyframe and .frame), initializer (initialize_in_motion, refine_window, standstill_init);
start-up is the process CPU (user + system, every thread) before Pipeline.run, output the process CPU
after it (smoothed states, the run directory), and the rest of the loop is the run's process CPU minus the
parts. The table gives, per part, the least over the passes in ms per camera frame and in s, beside the
budget: 10x real time at 20 Hz leaves 5 ms per frame (docs/measurements/frontend_speed.md).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile

CACHE = os.environ.get("PREVIO_RENDER_CACHE", "/tmp/previo_render_cache")
DEFAULT = os.path.join(CACHE, "figure-eight_30_0_euroc-texture_euroc-png", "mav0")
PARTS = ("start-up", "decode", "front-end", "back-end", "initializer", "rest of the loop", "output")


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def dataset_ready(dataset: str) -> bool:
    """Whether the dataset folder exists (else says how to make the default one)."""
    if os.path.isdir(dataset):
        return True
    print(f"no {dataset}: run `python bench/bench_pipeline.py --reobserve` first (it renders and caches it)")
    return False


def child_arguments(ap: argparse.ArgumentParser) -> None:
    """The arguments of a script whose passes are child processes (child_passes): the dataset, --passes and
    the hidden --child DATASET CONFIG OUT of one pass."""
    ap.add_argument("dataset", nargs="?", default=DEFAULT)
    ap.add_argument("--passes", type=int, default=3)
    ap.add_argument("--child", nargs=3, metavar=("DATASET", "CONFIG", "OUT"), help=argparse.SUPPRESS)


def run_child_or_check(args, child) -> int | None:
    """Runs the child pass when the process is one (--child), or says that the dataset is missing: the exit
    code then, else None (the caller runs its passes)."""
    if args.child:
        child(*args.child)
        return 0
    return None if dataset_ready(args.dataset) else 1


def child_passes(script: str, dataset: str, reobserve: tuple[str, ...], passes: int) -> dict[str, list]:
    """`passes` rounds of fresh `python script --child DATASET CONFIG OUT` processes, one per re-observation
    setting ("off" / "on") in each round (input.prefetch off); each child's last stdout line, parsed as JSON,
    listed per setting."""
    runs: dict[str, list] = {name: [] for name in reobserve}
    with tempfile.TemporaryDirectory(prefix="run-budget-") as tmp:
        for _ in range(passes):
            for name, done in runs.items():
                cfg = os.path.join(tmp, f"{name}.yaml")
                with open(cfg, "w") as f:
                    f.write(f"frontend: {{reobserve: {'true' if name == 'on' else 'false'}}}\ninput: {{prefetch: false}}\n")
                p = subprocess.run([sys.executable, script, "--child", dataset, cfg, os.path.join(tmp, "out")],
                                   check=True, capture_output=True, text=True)
                done.append(json.loads(p.stdout.strip().splitlines()[-1]))
    return runs


def child(dataset: str, config: str, out: str) -> None:
    """One instrumented `previo run`; prints the parts' CPU seconds and the frame count as JSON."""
    # What previo.cli does for `run` before numpy loads (here the patched modules load it first).
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    import previo.backend.keyframe_loop as kl
    import previo.datasets.frames as fr
    import previo.frontend.tracker as tr
    import previo.pipeline.runner as rn
    from previo.cli import main

    acc = dict.fromkeys(PARTS, 0.0)
    marks = {}

    from thread_timers import patch_timer

    patch_timer(fr.Frames, "image", acc, "decode")
    patch_timer(tr.Frontend, "process", acc, "front-end")
    patch_timer(kl.KeyframeLoop, "add_keyframe", acc, "back-end")
    patch_timer(kl.KeyframeLoop, "frame", acc, "back-end")
    for name in ("initialize_in_motion", "refine_window", "standstill_init"):
        patch_timer(rn, name, acc, "initializer")
    run = rn.Pipeline.run

    def run_marked(self, *a, **k):
        marks["start"] = _cpu()
        try:
            return run(self, *a, **k)
        finally:
            marks["end"] = _cpu()
    rn.Pipeline.run = run_marked
    assert main(["run", dataset, "--out", out, "--config", config, "--quiet"]) == 0
    total = _cpu()
    acc["start-up"] = marks["start"]
    acc["output"] = total - marks["end"]
    loop = marks["end"] - marks["start"]
    acc["rest of the loop"] = loop - sum(acc[p] for p in ("decode", "front-end", "back-end", "initializer"))
    with open(os.path.join(out, "run.json")) as f:
        frames = json.load(f)["frames"]["processed"]
    print(json.dumps({"parts": acc, "total": total, "frames": frames}))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    child_arguments(ap)
    args = ap.parse_args()
    if (code := run_child_or_check(args, child)) is not None:
        return code
    runs = child_passes(__file__, args.dataset, ("off", "on"), args.passes)
    n = runs["on"][0]["frames"]
    seconds = n / 20.0
    print(f"{args.dataset}: {n} frames ({seconds:g} s at 20 Hz), least of {args.passes} processes each; "
          f"budget at 10x real time: 5.00 ms per frame, {seconds / 10:.2f} s in all")
    print("| part | off ms/frame | off s | on ms/frame | on s |")
    print("| --- | --- | --- | --- | --- |")
    best = {k: {p: min(r["parts"][p] for r in v) for p in PARTS} for k, v in runs.items()}
    for p in PARTS:
        print(f"| {p} | {best['off'][p] / n * 1e3:.2f} | {best['off'][p]:.2f} | {best['on'][p] / n * 1e3:.2f} | "
              f"{best['on'][p]:.2f} |")
    tot = {k: min(r["total"] for r in v) for k, v in runs.items()}
    print(f"| whole process (least total) | {tot['off'] / n * 1e3:.2f} | {tot['off']:.2f} | {tot['on'] / n * 1e3:.2f} | "
          f"{tot['on']:.2f} |")
    print(f"real-time factor on one core: off {seconds / tot['off']:.1f}x, on {seconds / tot['on']:.1f}x (target 10x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
