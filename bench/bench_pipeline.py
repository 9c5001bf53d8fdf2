"""Whole-pipeline speed and accuracy (the pipeline's speed and accuracy requirements), in one process.

    python bench/bench_pipeline.py [--seconds 12] [--seed 0] [--passes 3]     (or: previo bench pipeline)
    python bench/bench_pipeline.py --accuracy [--seconds 15]                  ATE table, several sequences
    python bench/bench_pipeline.py --reobserve [--seconds 30] [--passes 3]    re-observation off / on, EuRoC texture

Speed: a rendered standstill-start sequence (752 x 480 EuRoC cam0, 20 Hz, as `previo demo`) and the real
V1_01 tracks (../shared/data/eqvio, back-end only) run through previo.pipeline.run_dataset (which runs
OpenCV on one thread): the images once on one thread (input.prefetch off) and once with the image decoding
prefetched in a second thread (the default), both with the PNGs as the renderer writes them and re-encoded
uncompressed; each run is repeated `passes` times and per frame the least time of the passes counts (the
machines here are shared; runs are deterministic, so the frames and keyframes are the same in every
pass). The table gives medians over frames, the mean whole-frame time, the real-time factors of the whole
run from wall and CPU time (sensor seconds / process seconds), and the CPU per frame split into the image
source alone (decoding, gyro hint, front-end: measured without the back-end) and the rest (back-end, loop,
set-up and output), so that the front-end's share stands apart from the back-end's. Then the PNG decoding
CPU time of the renderer's files, the raw ones and the real EuRoC V1_01 cam0 files (../shared/data/euroc).
Targets: front-end <= 4 ms per frame, whole pipeline >= 10x real time on one core; OpenVINS documents
12.8 ms per frame for its monocular pipeline (about 4x real time at 20 Hz).

Accuracy: ATE (SE(3) alignment, evo) of trajectory.txt (final) and trajectory_causal.txt (online) against
the simulator's ground truth for rendered sequences of several trajectories and seeds, beside the same
scenario run on the simulator's own feature tracks (no front-end, every input.keyframe_every-th frame a
keyframe); a markdown table (docs/pipeline.md).
"""

from __future__ import annotations

import argparse
import glob
import os
import shutil
import tempfile
import time

import cv2
import numpy as np
from previo.datasets.png import read_image
from previo.eval import ate, load_trajectory
from previo.frontend import FrontendConfig
from previo.pipeline import (
    Pipeline,
    PipelineConfig,
    run_dataset,
    smoothed_states,
    track_source,
)
from previo.pipeline.inputs import open_dataset
from previo.pipeline.output import _gt
from previo.pipeline.sources import image_source
from previo.sim import scenario, simulate
from previo.sim.render_dataset import write_rendered_euroc

TRACKS = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "eqvio",
                      "V1_01_easy_first30s_tracks.csv")
if not os.path.exists(TRACKS):
    TRACKS = "/work/shared/data/eqvio/V1_01_easy_first30s_tracks.csv"
EUROC_CAM0 = os.path.join(os.path.dirname(TRACKS), "..", "euroc", "V1_01_easy", "mav0")


def timed_passes(dataset, passes: int, out: str, config: PipelineConfig):
    """Per-frame least times over the passes: (timing (F, 5) array, keyframe mask, best CPU s, best wall s,
    data s)."""
    best, cpu, wall = None, [], []
    for k in range(passes):
        c0, w0 = time.process_time(), time.perf_counter()
        result, _ = run_dataset(dataset, os.path.join(out, f"pass{k}"), config)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
        t = np.array(result.timing, float)
        best = t if best is None else np.fmin(best, t)
    kf = {f.t_ns for f in result.frames if f.keyframe}
    return best, np.array([r[0] in kf for r in result.timing]), min(cpu), min(wall), result.data_s


def med(x) -> float:
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else float("nan")


def source_cpu_ms(dataset, passes: int) -> float:
    """Least over passes of the CPU ms per frame of the image source alone (decoding, gyro hint, front-end;
    no back-end), zero gyro bias: what the run costs without the back-end and the loop around it."""
    run = open_dataset(dataset)
    ds = run.dataset
    best = float("inf")
    for _ in range(passes):
        c0 = time.process_time()
        n = sum(1 for _ in image_source(ds.frames, ds.calibration, ds.imu, FrontendConfig(), lambda: np.zeros(3),
                                        prefetch=False))
        best = min(best, (time.process_time() - c0) / n * 1e3)
    return best


def uncompressed_copy(mav0: str, out: str) -> str:
    """The recording with its cam0 PNGs re-encoded uncompressed without row filters (zlib level 0,
    PNG filter none): what decoding costs when the writer does not compress."""
    dst = os.path.join(out, "mav0")
    shutil.copytree(mav0, dst)
    for p in glob.glob(os.path.join(dst, "cam0", "data", "*.png")):
        img = cv2.imread(p, cv2.IMREAD_UNCHANGED)
        cv2.imwrite(p, img, [cv2.IMWRITE_PNG_COMPRESSION, 0, cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_NONE])
    return dst


def decode_ms(paths: list[str], passes: int) -> float:
    """Least over passes of the CPU ms per image of previo's reader (read_image, as the pipeline reads them)."""
    best = float("inf")
    for _ in range(passes):
        c0 = time.process_time()
        for p in paths:
            read_image(p)
        best = min(best, (time.process_time() - c0) / len(paths) * 1e3)
    return best


def speed(args) -> None:
    cv2.setNumThreads(1)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-pipeline-") as tmp:
        s = scenario("standstill-start", args.seed, args.seconds)
        data = write_rendered_euroc(s, os.path.join(tmp, "data"))
        raw = uncompressed_copy(data, os.path.join(tmp, "raw"))
        one = PipelineConfig()
        one.input.prefetch = False
        sets = [(f"rendered {args.seconds:g} s, 1 thread", data, one),
                (f"rendered {args.seconds:g} s, prefetch", data, PipelineConfig()),
                (f"rendered {args.seconds:g} s, raw PNG, 1 thread", raw, one),
                (f"rendered {args.seconds:g} s, raw PNG, prefetch", raw, PipelineConfig())]
        if os.path.exists(TRACKS):
            sets.append(("real V1_01 30 s, track file", TRACKS, PipelineConfig()))
        for name, path, cfg in sets:
            t, kf, cpu, wall, data_s = timed_passes(path, args.passes, os.path.join(tmp, "out"), cfg)
            src = source_cpu_ms(path, args.passes) if path != TRACKS and not cfg.input.prefetch else float("nan")
            rows.append((name, len(t), int(kf.sum()), med(t[:, 1]), med(t[:, 2]), med(t[kf, 3]), med(t[:, 3]),
                         med(t[:, 4]), float(np.mean(t[:, 4])), data_s / wall, data_s / cpu, cpu / len(t) * 1e3, src))
        dec = [(name, decode_ms(sorted(glob.glob(os.path.join(d, "cam0", "data", "*.png")))[:40], args.passes))
               for name, d in (("renderer's PNG", data), ("raw PNG", raw), ("EuRoC V1_01 cam0 PNG", EUROC_CAM0))
               if os.path.isdir(os.path.join(d, "cam0", "data"))]
    print(f"{'sequence':34s} {'frames':>6s} {'kf':>4s} {'load':>6s} {'front':>6s} {'back/kf':>7s} {'back/fr':>7s} "
          f"{'whole':>6s} {'mean':>6s} {'RTF run':>7s} {'RTF cpu':>7s} {'cpu/fr':>6s} {'source':>6s} {'rest':>6s}")
    for name, n, nk, load, fe, bk, bf, whole, mean, wall_rtf, cpu_rtf, cpu_fr, src in rows:
        f = lambda v: "     -" if not np.isfinite(v) else f"{v:6.2f}"
        print(f"{name:34s} {n:6d} {nk:4d} {f(load)} {f(fe)} {f(bk):>7s} {f(bf):>7s} {f(whole)} {f(mean)} "
              f"{wall_rtf:6.1f}x {cpu_rtf:6.1f}x {f(cpu_fr)} {f(src)} {f(cpu_fr - src)}")
    print("ms: medians over frames of the per-frame least of the passes (load: PNG decoding, or waiting for the "
          "prefetched image; back/kf per keyframe; mean: whole ms per frame, mean). RTF run = sensor s / "
          "wall s of the best whole run; RTF cpu = sensor s / process CPU s (every thread). CPU ms per frame: "
          "cpu/fr the whole run, source the image source alone (decoding + gyro hint + front-end), rest = "
          "back-end, loop and run set-up/output. Raw PNG: the same images re-encoded uncompressed, no filter. "
          "Targets: front <= 4 ms, RTF >= 10x on one core; OpenVINS ~4x.")
    print("PNG decoding, CPU ms per image (previo read_image; bench/bench_png_decode.py compares readers): " + ", ".join(f"{n} {v:.2f}" for n, v in dec))


def _online_final(frames, smoothed, ref, onset_s: float) -> tuple:
    """(final rmse, online rmse, online max after onset_s) in cm, SE(3)-aligned (evo) on the whole run."""
    t = [f.t_ns for f in frames]
    fin = ate(_gt(t, smoothed), ref)
    onl = ate(_gt(t, [f.causal for f in frames]), ref)
    late = onl.errors[onl.t_s >= onset_s]
    return fin.rmse * 100, onl.rmse * 100, (late.max() if late.size else float("nan")) * 100


def compressed_copy(mav0: str, out: str, level: int = 3) -> str:
    """The recording with its cam0 PNGs re-encoded at zlib `level` with OpenCV's default (adaptive) row
    filters. Level 0 stores them uncompressed with Paeth / Average / Sub rows, as EuRoC's own files are
    (the same 362 KB per 752 x 480 image); level 3 compresses them (decoding takes about twice as long)."""
    dst = os.path.join(out, "mav0")
    shutil.copytree(mav0, dst)
    for p in glob.glob(os.path.join(dst, "cam0", "data", "*.png")):
        cv2.imwrite(p, cv2.imread(p, cv2.IMREAD_UNCHANGED), [cv2.IMWRITE_PNG_COMPRESSION, level])
    return dst


def process_cpu_s(dataset: str, out: str, config: str, passes: int) -> float:
    """Least over passes of the user + system CPU seconds of a whole `previo run` process (interpreter
    start-up, imports, reading, the run, writing the run directory), one OpenCV thread in the image
    source as always."""
    import resource
    import subprocess
    import sys

    best = float("inf")
    for _ in range(passes):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run([sys.executable, "-c", "import sys; from previo.cli import main; sys.exit(main())", "run", dataset,
                        "--out", out, "--config", config, "--quiet"], check=True, stdout=subprocess.DEVNULL)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        best = min(best, r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    return best


def reobserve(args) -> None:
    """Re-observation of old landmarks in the whole pipeline (docs/frontend.md, Re-observation): the
    figure-eight (returns to the same walls every 12 s) in a room textured with the EuRoC V1_01 cam0
    images, with its PNGs stored as EuRoC's own (uncompressed, row filters) and zlib-compressed (level 3),
    cached under $PREVIO_RENDER_CACHE (default /tmp/previo_render_cache); run by
    previo.pipeline.run_dataset (one OpenCV thread, prefetch) with frontend.reobserve off and on; per-frame
    least of the passes; ATE of trajectory.txt (fixed-lag
    smoother) against the simulator's ground truth; and the CPU time of whole `previo run` processes."""
    cv2.setNumThreads(1)
    tex = os.path.join(EUROC_CAM0, "cam0", "data")
    if not os.path.isdir(tex):
        print(f"no EuRoC cam0 image at {tex}: --reobserve skipped")
        return
    print(f"figure-eight {args.seconds:g} s seed {args.seed}, EuRoC texture")
    print(f"{'PNG':>10s} {'reobserve':>9s} {'frames':>6s} {'kf':>4s} {'decode':>6s} {'front':>6s} {'whole':>6s} "
          f"{'RTF run':>7s} {'RTF cpu':>7s} {'cpu/fr':>6s} {'process':>7s} {'RTF proc':>8s} {'ATE m':>7s}")
    cache = os.environ.get("PREVIO_RENDER_CACHE", "/tmp/previo_render_cache")
    base = os.path.join(cache, f"figure-eight_{args.seconds:g}_{args.seed}_euroc-texture")
    with tempfile.TemporaryDirectory(prefix="bench-pipeline-") as tmp:
        if not os.path.isdir(os.path.join(base, "mav0")):
            s = scenario("figure-eight", args.seed, args.seconds)
            compressed_copy(write_rendered_euroc(s, os.path.join(tmp, "raw"), texture_source=tex), base)
        stored = base + "_euroc-png"
        if not os.path.isdir(os.path.join(stored, "mav0")):
            compressed_copy(os.path.join(base, "mav0"), stored, level=0)
        for png, root in (("as EuRoC", stored), ("zlib 3", base)):
            data = os.path.join(root, "mav0")
            gt = load_trajectory(os.path.join(data, "state_groundtruth_estimate0", "data.csv"))
            dec = decode_ms(sorted(glob.glob(os.path.join(data, "cam0", "data", "*.png")))[:40], args.passes)
            for name, fe in (("off", {}), ("on", {"reobserve": True})):
                cfg = PipelineConfig()
                cfg.frontend = FrontendConfig(**fe)
                out = os.path.join(tmp, "out")
                t, kf, cpu, wall, data_s = timed_passes(data, args.passes, out, cfg)
                e = ate(load_trajectory(os.path.join(out, "pass0", "trajectory.txt")), gt)
                yml = os.path.join(tmp, "config.yaml")
                with open(yml, "w") as f:
                    f.write("frontend: {" + ", ".join(f"{k}: {str(v).lower()}" for k, v in fe.items()) + "}\n")
                proc = process_cpu_s(data, os.path.join(tmp, "proc"), yml, args.passes)
                print(f"{png:>10s} {name:>9s} {len(t):6d} {int(kf.sum()):4d} {dec:6.2f} {med(t[:, 2]):6.2f} "
                      f"{med(t[:, 4]):6.2f} {data_s / wall:6.1f}x {data_s / cpu:6.1f}x {cpu / len(t) * 1e3:6.2f} "
                      f"{proc:6.2f}s {data_s / proc:7.1f}x {e.rmse:7.4f}", flush=True)
    print("decode: CPU ms per PNG (previo read_image); front, whole: median ms per frame; RTF run / cpu = sensor s / wall or "
          "process CPU s of the best in-process run (run_dataset; set-up and output included, interpreter start-up and "
          "imports not); cpu/fr: its CPU ms per frame; process: user + system CPU s of the best whole `previo run` "
          "process (start-up, imports and output included), RTF proc = sensor s / that. Targets: front <= 3 ms, "
          "RTF >= 10x on one core.")


def accuracy(args) -> None:
    """Final (trajectory.txt) and online (trajectory_causal.txt) ATE, from rendered images and from the
    simulator's own tracks; the online maximum after the motion starts (the standstill-start scenarios
    ramp in from 4 s)."""
    cases = [("standstill-start", 0), ("standstill-start", 1), ("standstill-start", 2), ("euroc-like", 0),
             ("euroc-like", 2), ("figure-eight", 0)]
    print("| scenario | seed | init | posed | images: final | online | online max after onset | online / final "
          "| tracks: final | online | online max after onset | online / final |")
    print("| --- | ---: | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    with tempfile.TemporaryDirectory(prefix="bench-pipeline-acc-") as tmp:
        for name, seed in cases:
            s = scenario(name, seed, args.seconds)
            onset = 4.0 if name == "standstill-start" else 0.0
            data = write_rendered_euroc(s, os.path.join(tmp, f"{name}-{seed}"))
            out = os.path.join(tmp, f"{name}-{seed}-run")
            _, summ = run_dataset(data, out)
            ref = load_trajectory(summ["groundtruth"])
            try:
                fi, on, mx = (ate(load_trajectory(os.path.join(out, f)), ref) for f in
                              ("trajectory.txt", "trajectory_causal.txt", "trajectory_causal.txt"))
                late = mx.errors[mx.t_s >= onset]
                img = f"{fi.rmse * 100:.2f} | {on.rmse * 100:.2f} | {late.max() * 100:.2f} | {on.rmse / fi.rmse:.2f}"
            except Exception as e:  # noqa: BLE001 - report and continue the table
                img = f"failed: {type(e).__name__} | | |"
            ds = simulate(s)
            p = Pipeline(ds.imu, ds.calibration, ds.calibration.imu)
            r = p.run(track_source(ds.tracks, PipelineConfig().input.keyframe_every))
            tf, to, tm = _online_final(r.frames, smoothed_states(r, p.imu, ds.calibration.imu), ds.ground_truth, onset)
            init = summ["segments"][0]["method"] if summ["segments"] else "none"
            posed = f"{summ['frames']['posed']}/{summ['frames']['processed']}"
            print(f"| {name} | {seed} | {init} | {posed} | {img} | {tf:.2f} | {to:.2f} | {tm:.2f} | {to / tf:.2f} |",
                  flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=None, help="sequence length (default 12 s; 15 s for --accuracy)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--passes", type=int, default=3)
    ap.add_argument("--accuracy", action="store_true", help="the ATE table instead of the speed table")
    ap.add_argument("--reobserve", action="store_true",
                    help="re-observation off / on: speed and ATE on a 30 s figure-eight with EuRoC texture")
    args = ap.parse_args()
    if args.reobserve:
        args.seconds = args.seconds or 30.0
        reobserve(args)
        return 0
    if args.accuracy:
        args.seconds = args.seconds or 15.0
        accuracy(args)
    else:
        args.seconds = args.seconds or 12.0
        speed(args)


if __name__ == "__main__":
    main()
