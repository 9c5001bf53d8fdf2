"""How much of the front-end's and the back-end's CPU in a whole `previo run` is compiled code, and how much
is the Python and numpy around it.

    python bench/python_share.py [--passes 3] [--reobserve off|on] [DATASET]   (default: run_budget's)

Each pass is a fresh `previo run` process (input.prefetch off, as in run_budget.py). Inside it the thread
CPU of Frontend.process and of the keyframe loop (KeyframeLoop.add_keyframe and .frame) is summed, and
within them the time in the compiled calls: OpenCV's functions (and the FAST detector's `detect`) and the
front-end's previo._core functions, and the smoother's own methods. The rest of each part is its Python
and numpy. The table gives the least over the passes in ms per camera frame (the timers add ~1 us per
timed call: 30-50 calls per frame).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from run_budget import child_arguments, child_passes, run_child_or_check

CV2_CALLS = ("calcOpticalFlowPyrLK", "findFundamentalMat", "findHomography", "projectPoints", "undistortPoints",
             "pyrDown", "meanStdDev", "norm", "KeyPoint_convert", "cvtColor")
SMOOTHER_CALLS = ("add_keyframe", "refine_frame", "release_stationary")


def child(dataset: str, config: str, out: str) -> None:
    """One instrumented `previo run`; prints the parts' thread CPU seconds and the frame count as JSON."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as previo.cli does before numpy loads
    import time

    import cv2
    from thread_timers import patch_timer

    import previo.backend.keyframe_loop as kl
    import previo.frontend.patch_align as pa
    import previo.frontend.reproject as rp
    import previo.frontend.tracker as tr
    from previo.cli import main

    acc = dict.fromkeys(("front-end", "of it compiled", "back-end", "of it the smoother"), 0.0)
    patch_timer(tr.Frontend, "process", acc, "front-end")
    for name in CV2_CALLS:
        patch_timer(cv2, name, acc, "of it compiled")
    for owner, names in ((rp, ("map_points_in_view", "patch_plane_points", "pick_one_per_cell", "search_map_points")),
                         (pa, ("_texture", "_tiles"))):
        for name in names:
            patch_timer(owner, name, acc, "of it compiled")

    class TimedFast:  # the FAST detector is a cv2 object: its detect is timed through this wrapper
        def __init__(self, fast):
            self._fast = fast

        def detect(self, image):
            t0 = time.thread_time()
            try:
                return self._fast.detect(image)
            finally:
                acc["of it compiled"] += time.thread_time() - t0

    create = cv2.FastFeatureDetector_create
    cv2.FastFeatureDetector_create = lambda *a, **k: TimedFast(create(*a, **k))

    class TimedSmoother:  # forwards to the smoother, timing its updates
        def __init__(self, sm):
            object.__setattr__(self, "_sm", sm)

        def __getattr__(self, name):
            f = getattr(self._sm, name)
            if name not in SMOOTHER_CALLS:
                return f

            def timed(*a, **k):
                t0 = time.thread_time()
                try:
                    return f(*a, **k)
                finally:
                    acc["of it the smoother"] += time.thread_time() - t0
            return timed

    make = kl.make_smoother
    kl.make_smoother = lambda *a, **k: TimedSmoother(make(*a, **k))
    patch_timer(kl.KeyframeLoop, "add_keyframe", acc, "back-end")
    patch_timer(kl.KeyframeLoop, "frame", acc, "back-end")
    assert main(["run", dataset, "--out", out, "--config", config, "--quiet"]) == 0
    with open(os.path.join(out, "run.json")) as f:
        frames = json.load(f)["frames"]["processed"]
    print(json.dumps({"parts": acc, "frames": frames}))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    child_arguments(ap)
    ap.add_argument("--reobserve", choices=("off", "on"), default="on")
    args = ap.parse_args()
    if (code := run_child_or_check(args, child)) is not None:
        return code
    runs = child_passes(__file__, args.dataset, (args.reobserve,), args.passes)[args.reobserve]
    n = runs[0]["frames"]
    ms = {k: min(r["parts"][k] for r in runs) / n * 1e3 for k in runs[0]["parts"]}
    rest = {"front-end": min((r["parts"]["front-end"] - r["parts"]["of it compiled"]) for r in runs) / n * 1e3,
            "back-end": min((r["parts"]["back-end"] - r["parts"]["of it the smoother"]) for r in runs) / n * 1e3}
    print(f"{args.dataset}: {n} frames, re-observation {args.reobserve}, least of {args.passes} processes, "
          "thread CPU ms per frame")
    print("| part | all | compiled | Python and numpy |")
    print("| --- | ---: | ---: | ---: |")
    print(f"| front-end (Frontend.process) | {ms['front-end']:.3f} | {ms['of it compiled']:.3f} | {rest['front-end']:.3f} |")
    print(f"| back-end (KeyframeLoop.add_keyframe, .frame) | {ms['back-end']:.3f} | {ms['of it the smoother']:.3f} | "
          f"{rest['back-end']:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
