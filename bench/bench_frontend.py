"""Front-end and renderer speed on a rendered EuRoC-like sequence (752 x 480, 20 Hz), in one process.

    python bench/bench_frontend.py [--seconds 6] [--seed 0] [--scenarios] [--euroc-warp]   (or: previo bench frontend)
    python bench/bench_frontend.py --reobserve [--seconds 30]   (re-observation of old landmarks, reobserve_bench.py)
    python bench/bench_frontend.py --reobserve-speed            (its CPU per frame on EuRoC texture)

Frames: the `euroc-like` scenario's flight rendered in the default textured room with EuRoC cam0
(pinhole + radial-tangential), exposure flicker and pixel noise. Each configuration runs the whole sequence
once to warm up, then 3 times; per frame the least of the 3 counts (the machines here are shared), and the
table gives medians over frames: previo.frontend.Frontend with the gyro hint, at OpenCV's default thread
count and at cv2.setNumThreads(1), with per-stage medians, beside a reference in the same process: the minimal OpenCV tracker (Shi-Tomasi corners every frame, one forward
pyramidal KLT pass, no outlier rejection, no bookkeeping). Target (the front-end speed requirement): <= 4 ms per frame; Forster et
al. report 3 ms for their SVO front-end on an i7 laptop. Then the renderer: ms per frame with and without
motion blur, and the time 20 s at 20 Hz would take.
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np
from previo.datasets.calibration import Calibration
from previo.frontend import Frontend, FrontendConfig, camera_rotation
from previo.sim.render import Renderer, render_frames
from previo.sim.render_truth import track_accuracy
from previo.sim.scenarios import scenario

PASSES = 3


def reference_tracker(frames, cfg: FrontendConfig):
    """Minimal OpenCV tracker: detect max_features Shi-Tomasi corners each frame, track them forward."""
    prev = None
    times = []
    for _, img in frames:
        t0 = time.perf_counter()
        pts = cv2.goodFeaturesToTrack(img, cfg.max_features, 0.01, cfg.min_distance)
        if prev is not None and prev[1] is not None:
            cv2.calcOpticalFlowPyrLK(prev[0], img, prev[1], None, winSize=(cfg.klt_window, cfg.klt_window),
                                     maxLevel=cfg.klt_levels)
        prev = (img, pts)
        times.append(time.perf_counter() - t0)
    return np.array(times) * 1e3


def run_frontend(frames, hints, calibration, cfg):
    """Outputs, wall-clock and CPU (process) ms per frame; CPU time is what the front-end costs when the
    machine is shared (it counts every OpenCV thread)."""
    fe = Frontend(calibration, cfg)
    out, wall, cpu = [], [], []
    for (t, img), h in zip(frames, hints):
        w0, c0 = time.perf_counter(), time.process_time()
        out.append(fe.process(t, img, h))
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return out, np.array(wall[1:]) * 1e3, np.array(cpu[1:]) * 1e3


def time_render(renderer, trajectory, times, **kw) -> tuple[float, float]:
    """Wall-clock and CPU ms per rendered frame."""
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in render_frames(renderer, trajectory, times, **kw):
        pass
    return (time.perf_counter() - t0) / len(times) * 1e3, (time.process_time() - c0) / len(times) * 1e3


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--euroc-warp", action="store_true",
                    help="also: a real EuRoC cam0 image under known rotations, default and 15x15 KLT windows")
    ap.add_argument("--reobserve", action="store_true",
                    help="only: re-observation of old landmarks on a rendered figure-eight (and repeated texture)")
    ap.add_argument("--reobserve-speed", action="store_true",
                    help="only: front-end CPU with re-observation off / on, figure-eight with EuRoC texture")
    ap.add_argument("--scenarios", action="store_true",
                    help="also: tracking accuracy against rendered truth on several scenarios, with and without gyro")
    args = ap.parse_args()
    if args.reobserve_speed:
        from reobserve_bench import euroc_texture_speed_table

        euroc_texture_speed_table(args.seconds if args.seconds != 6.0 else 30.0, args.seed)
        return 0
    if args.reobserve:
        from reobserve_bench import reobserve_tables

        reobserve_tables(args.seconds if args.seconds != 6.0 else 30.0, args.seed)
        return 0

    sc = scenario("euroc-like", seed=args.seed, duration=args.seconds)
    cal = Calibration.euroc_default()
    times = (sc.camera_stamps - sc.t0_ns) * 1e-9
    t0 = time.perf_counter()
    renderer = Renderer(cal, seed=args.seed)
    setup_s = time.perf_counter() - t0
    frames = list(render_frames(renderer, sc.trajectory, times, seed=args.seed))
    render_ms = time_render(renderer, sc.trajectory, times[:10], seed=args.seed)
    blur_ms = time_render(renderer, sc.trajectory, times[:5], seed=args.seed, exposure_s=0.005, blur_samples=5)
    s = sc.trajectory.evaluate(times)
    R_BC = cal.T_BC[:3, :3]
    hints = [None] + [camera_rotation(R_BC, a.T @ b) for a, b in zip(s.R[:-1], s.R[1:])]
    cfg = FrontendConfig()

    default_threads = cv2.getNumThreads()
    rows = []
    outputs: list = []
    for threads in (default_threads, 1):
        cv2.setNumThreads(threads)
        run_frontend(frames, hints, cal, cfg)  # warm-up pass
        # The runs are deterministic: per frame, the least of PASSES runs is its cost with the least
        # interference from other jobs on a shared machine; the table gives the median over frames.
        passes = [run_frontend(frames, hints, cal, cfg) for _ in range(PASSES)]
        out = passes[0][0]
        outputs = outputs or out  # the default-thread run
        wall = np.min([p[1] for p in passes], axis=0)
        cpu = np.min([p[2] for p in passes], axis=0)
        ref = np.median(np.min([reference_tracker(frames, cfg)[1:] for _ in range(PASSES)], axis=0))
        stage = {k: np.median(np.min([[f.stats.timing_ms.get(k, 0.0) for f in p[0][1:]] for p in passes], axis=0))
                 for k in ("klt", "ransac", "detect")}
        rows.append((threads, np.median(wall), np.percentile(wall, 90), np.median(cpu), stage, ref))
    cv2.setNumThreads(default_threads)

    n = len(frames)
    print(f"front-end on {n} rendered frames of 752x480 (euroc-like seed {args.seed}, {args.seconds:g} s, 20 Hz), "
          f"max_features={cfg.max_features}, klt {cfg.klt_window}x{cfg.klt_window}, {cfg.gyro_levels + 1} levels with the "
          f"gyro hint ({cfg.klt_levels + 1} without; the reference tracker's)")
    print(f"{'threads':>7} | {'median ms':>9} | {'p90 ms':>7} | {'CPU ms':>6} | {'klt':>5} | {'ransac':>6} | "
          f"{'detect':>6} | {'reference ms':>12} | {'ratio':>5} | target 4 ms")
    for threads, med, p90, cpu, st, ref in rows:
        print(f"{threads:>7} | {med:9.2f} | {p90:7.2f} | {cpu:6.2f} | {st['klt']:5.2f} | {st['ransac']:6.2f} | "
              f"{st['detect']:6.2f} | {ref:12.2f} | {med / ref:5.2f} | {'met' if med <= 4.0 else 'MISSED'}")
    print(f"(per frame the least of {PASSES} identical passes, then median / 90th percentile over frames; wall clock,"
          " CPU = process time of all threads; stages: wall; reference: Shi-Tomasi every frame + one forward KLT,"
          " no checks; ratio = previo / reference)")

    stats = [f.stats for f in outputs]
    acc = track_accuracy(renderer, s.R, s.p, outputs)
    print(f"tracks per frame {np.mean([len(f) for f in outputs]):.0f}, new {np.mean([x.new for x in stats]):.1f}, "
          f"rejected fb {np.mean([x.rejected_fb for x in stats]):.1f}, ransac {np.mean([x.rejected_ransac for x in stats]):.1f}"
          f", keyframes {sum(x.is_keyframe for x in stats)} / {n}")
    print(f"accuracy vs rendered truth: median {acc.median_error():.3f} px, p95 {acc.percentile(95):.3f} px, "
          f"outliers (> 3 px) {100 * acc.outlier_rate():.2f} %, median track length {np.median(acc.track_lengths):.0f}")
    print()
    print(f"renderer: setup {setup_s:.2f} s (pixel rays + texture); per frame {render_ms[0]:.1f} ms wall, "
          f"{render_ms[1]:.1f} ms CPU; with 5-sample motion blur {blur_ms[0]:.1f} ms wall, {blur_ms[1]:.1f} ms CPU")
    print(f"20 s at 20 Hz (400 frames): {400 * render_ms[0] / 1e3:.1f} s wall, {400 * render_ms[1] / 1e3:.1f} s CPU "
          f"({400 * blur_ms[0] / 1e3:.1f} s / {400 * blur_ms[1] / 1e3:.1f} s blurred)")
    if args.euroc_warp:
        euroc_warp_table()
    if args.scenarios:
        accuracy_table(args.seconds, args.seed, cal)
    return 0


def euroc_warp_table() -> None:
    """Real texture under known motion: the first V1_01 cam0 image (../shared/data/euroc) as seen by a
    pinhole camera rotating about a fixed axis (40 frames of 0.15 rad sin(2 pi f t), f = 0.5 and 1.5 Hz, at
    20 Hz: peak 0.5 and 1.4 rad/s), each frame the warp K R^T K^-1 of it plus N(0, 2) grey levels, with the
    gyro hint. Errors: each observation mapped back to the first image against its track's first
    observation (drift), in pixels. Levels: without a hint / with one / backward pass."""
    import glob
    import os

    from previo.datasets import CameraModel
    from previo.frontend import CameraPoints
    from previo.geometry import so3_exp

    files = sorted(glob.glob(os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "euroc", "V1_01_easy",
                                          "mav0", "cam0", "data", "*.png")))
    files = files or sorted(glob.glob("/work/shared/data/euroc/V1_01_easy/mav0/cam0/data/*.png"))
    if not files:
        print("no EuRoC cam0 image in ../shared/data: --euroc-warp skipped")
        return
    img0 = cv2.imread(files[0], cv2.IMREAD_GRAYSCALE).astype(np.float32)
    cam = CameraPoints(CameraModel((458.654, 457.296, 367.215, 248.375), resolution=(752, 480)))
    K, Kinv = cam.K, np.linalg.inv(cam.K)
    axis = np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])
    old = FrontendConfig(klt_window=15, klt_levels=3, gyro_levels=3, fb_levels=1)
    print()
    print("real EuRoC texture under known rotation (V1_01 cam0 frame 0 warped, pinhole, 40 frames at 20 Hz)")
    print(f"{'Hz':>4} | {'KLT':>22} | {'median px':>9} | {'p95 px':>6} | {'> 3 px %':>8} | min tracked")
    for freq in (0.5, 1.5):
        for name, cfg in (("11x11, levels 5/3/1", FrontendConfig()), ("15x15, levels 4/4/2", old)):
            rng = np.random.default_rng(0)
            fe = Frontend(cam, cfg)
            R_prev, first, errs, tracked = np.eye(3), {}, [], []
            for k in range(40):
                R = so3_exp(axis * 0.15 * np.sin(2 * np.pi * freq * k * 0.05))  # R_{C0 Ck}
                H = K @ R.T @ Kinv  # pixels of C0 -> pixels of Ck (every point at infinity)
                img = cv2.warpPerspective(img0, H, (752, 480), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
                img = np.clip(img + rng.normal(0, 2, img.shape), 0, 255).astype(np.uint8)
                out = fe.process(k * 50_000_000, img, None if k == 0 else R_prev.T @ R)
                R_prev = R
                back = np.c_[out.pixels, np.ones(len(out))] @ np.linalg.inv(H).T
                for i, p0 in zip(out.ids, back[:, :2] / back[:, 2:]):
                    if int(i) in first:
                        errs.append(np.linalg.norm(p0 - first[int(i)]))
                    else:
                        first[int(i)] = p0
                tracked.append(out.stats.tracked)
            e = np.array(errs)
            print(f"{freq:4.1f} | {name:>22} | {np.median(e):9.3f} | {np.percentile(e, 95):6.2f} | "
                  f"{100 * np.mean(e > 3):8.2f} | {min(tracked[1:])}")


def accuracy_table(seconds: float, seed: int, cal) -> None:
    """Track accuracy against rendered truth per scenario (images along the ground-truth motion)."""
    from previo.sim.simulate import truth_trajectory

    print()
    print(f"tracking accuracy against rendered truth ({seconds:g} s per scenario, seed {seed})")
    print(f"{'scenario':>17} | {'gyro':>4} | {'median px':>9} | {'p95 px':>6} | {'> 3 px %':>8} | {'track len':>9} | "
          f"{'min tracks':>10} | keyframes")
    for name in ("euroc-like", "standstill-start", "figure-eight", "pure-rotation"):
        sc = scenario(name, seed=seed, duration=seconds)
        traj = truth_trajectory(sc)
        times = (sc.camera_stamps - sc.t0_ns) * 1e-9
        renderer = Renderer(cal, seed=seed)
        frames = list(render_frames(renderer, traj, times, seed=seed))
        s = traj.evaluate(times)
        R_BC = cal.T_BC[:3, :3]
        hints = [None] + [camera_rotation(R_BC, a.T @ b) for a, b in zip(s.R[:-1], s.R[1:])]
        for gyro in (True, False):
            out, _, _ = run_frontend(frames, hints if gyro else [None] * len(frames), cal, FrontendConfig())
            acc = track_accuracy(renderer, s.R, s.p, out)
            print(f"{name:>17} | {'yes' if gyro else 'no':>4} | {acc.median_error():9.3f} | {acc.percentile(95):6.2f} | "
                  f"{100 * acc.outlier_rate():8.2f} | {np.median(acc.track_lengths):9.0f} | "
                  f"{min(len(f) for f in out):10d} | {sum(f.is_keyframe for f in out)}")


if __name__ == "__main__":
    raise SystemExit(main())
