"""Re-observation of old landmarks (`python bench/bench_frontend.py --reobserve`; docs/frontend.md,
Re-observation): the figure-eight scenario (12 s loops past the same walls) rendered in the default room,
with procedural texture and with a repeated one (one 240 x 240 texel tile, 1.2 m, on every face), tracked
with the true camera pose per frame, with re-observation off and on.

Per run: the share of observations of landmarks first seen more than 10 s earlier; their pixel error
against rendered truth (each landmark anchored at the surface point of its first observation; an
observation whose anchor is out of view counts as an error beyond 3 px); re-identifications (an id seen
again after frames without it) and the wrong ones (more than 3 px from its anchor's projection: an old id
put on a different 3D point); front-end time per frame (median over frames, one OpenCV thread: wall clock,
and the thread's CPU time, which other jobs on a shared machine inflate less).
Renders are cached as .npy under $PREVIO_RENDER_CACHE (default /tmp/previo_render_cache).
"""

from __future__ import annotations

import os
import time
from itertools import pairwise

import cv2
import numpy as np
from previo.datasets.calibration import Calibration
from previo.frontend import Frontend, FrontendConfig
from previo.sim.render import (
    Renderer,
    Room,
    RoomTexture,
    procedural_face,
    render_frames,
)
from previo.sim.scenarios import scenario
from previo.sim.simulate import truth_trajectory

CACHE = os.environ.get("PREVIO_RENDER_CACHE", "/tmp/previo_render_cache")


def texture_source(kind: str, seed: int) -> str:
    """'procedural', or a folder holding one 240 x 240 procedural tile (every face repeats it)."""
    if kind == "procedural":
        return kind
    folder = os.path.join(CACHE, f"tile_{seed}")
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, "tile.png")
    if not os.path.exists(path):
        tile = procedural_face((240, 240), np.random.default_rng(seed), 0.005)
        cv2.imwrite(path, np.clip(np.rint(tile), 0, 255).astype(np.uint8))
    return folder


def rendered(name: str, seconds: float, kind: str, seed: int):
    """(frames (N, H, W) uint8, t_ns (N,), camera poses T_WC (N, 4, 4), renderer, R_WB, p_WB)."""
    sc = scenario(name, seed=seed, duration=seconds)
    traj = truth_trajectory(sc)
    times = (sc.camera_stamps - sc.t0_ns) * 1e-9
    cal = Calibration.euroc_default()
    room = Room()
    renderer = Renderer(cal, room, RoomTexture(room, seed, texture_source(kind, seed)))
    os.makedirs(CACHE, exist_ok=True)
    path = os.path.join(CACHE, f"{name}_{seconds:g}_{kind}_{seed}.npy")
    if os.path.exists(path):
        frames = np.load(path)
    else:
        frames = np.stack([im for _, im in render_frames(renderer, traj, times, seed=seed)])
        np.save(path, frames)
    s = traj.evaluate(times)
    T = np.tile(np.eye(4), (len(times), 1, 1))
    T[:, :3, :3] = s.R
    T[:, :3, 3] = s.p
    t_ns = np.rint(times * 1e9).astype(np.int64)
    return frames, t_ns, T @ cal.T_BC, renderer, s.R, s.p


def run(frames, t_ns, T_WC, cfg: FrontendConfig, hints):
    fe = Frontend(Calibration.euroc_default(), cfg)
    out, wall, cpu = [], [], []
    for img, t, T, h in zip(frames, t_ns, T_WC, hints):
        w0, c0 = time.perf_counter(), time.thread_time()
        out.append(fe.process(int(t), img, h, pose=T))
        wall.append(time.perf_counter() - w0)
        cpu.append(time.thread_time() - c0)
    return out, np.array(wall[1:]) * 1e3, np.array(cpu[1:]) * 1e3


def metrics(out, t_ns, renderer, R_WB, p_WB, old_s: float = 10.0) -> dict:
    first_t: dict[int, int] = {}
    anchor: dict[int, np.ndarray] = {}
    last_frame: dict[int, int] = {}
    old_err, n_obs, reid, wrong = [], 0, 0, 0
    for k, (fr, R, p) in enumerate(zip(out, R_WB, p_WB)):
        if len(fr) == 0:
            continue
        new = [i for i, lid in enumerate(fr.ids) if int(lid) not in anchor]
        if new:
            X = renderer.surface_points(R, p, fr.pixels[new])
            for i, x in zip(new, X):
                anchor[int(fr.ids[i])], first_t[int(fr.ids[i])] = x, int(t_ns[k])
        X = np.array([anchor[int(lid)] for lid in fr.ids])
        uv, vis = renderer.project(R, p, X)
        err = np.where(vis, np.linalg.norm(uv - fr.pixels, axis=1), np.inf)
        age = np.array([(t_ns[k] - first_t[int(lid)]) * 1e-9 for lid in fr.ids])
        old_err.append(err[age > old_s])
        n_obs += len(fr)
        back = np.array([int(lid) in last_frame and last_frame[int(lid)] < k - 1 for lid in fr.ids])
        reid += int(np.count_nonzero(back))
        wrong += int(np.count_nonzero(back & (err > 3.0)))
        last_frame.update({int(lid): k for lid in fr.ids})
    e = np.concatenate(old_err) if old_err else np.zeros(0)
    fin = e[np.isfinite(e)]
    return {"share_old": len(e) / max(n_obs, 1), "median": float(np.median(fin)) if len(fin) else float("nan"),
            "p95": float(np.percentile(e, 95)) if len(e) else float("nan"),
            "over3": float(np.mean(e > 3.0)) if len(e) else float("nan"), "reid": reid, "wrong": wrong,
            "n_old": len(e)}


def perturbed(T_WC: np.ndarray, t_ns: np.ndarray, error_m: float, seed: int = 5) -> np.ndarray:
    """Camera poses with a slowly varying error, as of a drifting estimate: per axis error_m sin(0.7 t + a)
    [m] in position and 10 error_m [deg] sin(0.9 t + b) in attitude (0.03: 3 cm and 0.3 deg)."""
    from previo.geometry import so3_exp

    rng = np.random.default_rng(seed)
    ph = rng.uniform(0, 2 * np.pi, 6)
    out = T_WC.copy()
    for k, t in enumerate(t_ns * 1e-9):
        out[k, :3, 3] += error_m * np.sin(0.7 * t + ph[:3])
        out[k, :3, :3] = so3_exp(np.deg2rad(10 * error_m) * np.sin(0.9 * t + ph[3:])) @ out[k, :3, :3]
    return out


def reobserve_tables(seconds: float, seed: int) -> None:
    from previo.frontend import camera_rotation

    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    print(f"re-observation on figure-eight ({seconds:g} s, 752x480, 20 Hz, seed {seed}), gyro hints; old = first seen"
          " > 10 s earlier; one OpenCV thread; pose: true, or with an error of 3 cm / 0.3 deg per axis (slow sines)")
    print(f"{'texture':>10} | {'reobserve':>9} | {'pose':>5} | {'old obs %':>9} | {'old median px':>13} | {'old p95 px':>10} | "
          f"{'old > 3 px %':>12} | {'re-ids':>6} | {'wrong':>5} | {'ms median':>9} | {'ms p90':>6} | {'CPU ms':>6} | "
          "reobserve + map ms")
    try:
        for kind in ("procedural", "repeated"):
            frames, t_ns, T_WC, renderer, R, p = rendered("figure-eight", seconds, kind, seed)
            R_BC = Calibration.euroc_default().T_BC[:3, :3]
            hints = [None] + [camera_rotation(R_BC, a.T @ b) for a, b in pairwise(R)]
            for on, err in ((False, 0.0), (True, 0.0), (True, 0.03)):
                poses = T_WC if err == 0 else perturbed(T_WC, t_ns, err)
                out, ms, cpu = run(frames, t_ns, poses, FrontendConfig(reobserve=on), hints)
                m = metrics(out, t_ns, renderer, R, p)
                rms = np.median([f.stats.timing_ms.get("reobserve", 0.0) + f.stats.timing_ms.get("map", 0.0)
                                 for f in out[1:]])
                print(f"{kind:>10} | {'on' if on else 'off':>9} | {'true' if err == 0 else '3 cm':>5} | "
                      f"{100 * m['share_old']:9.2f} | {m['median']:13.3f} | "
                      f"{m['p95']:10.2f} | {100 * m['over3']:12.2f} | {m['reid']:6d} | {m['wrong']:5d} | "
                      f"{np.median(ms):9.2f} | {np.percentile(ms, 90):6.2f} | {np.median(cpu):6.2f} | {rms:.2f}")
        speed_table(seconds, seed)
        motion_prior_table(seconds, seed)
        batch_ate(seconds, seed)
    finally:
        cv2.setNumThreads(threads)


def speed_table(seconds: float, seed: int, passes: int = 3) -> None:
    """Front-end time per frame with re-observation off and on (true poses, procedural texture): per frame
    the least of `passes` identical runs (the machines here are shared), then medians over frames."""
    from previo.frontend import camera_rotation

    frames, t_ns, T_WC, _, R, _ = rendered("figure-eight", seconds, "procedural", seed)
    R_BC = Calibration.euroc_default().T_BC[:3, :3]
    hints = [None] + [camera_rotation(R_BC, a.T @ b) for a, b in pairwise(R)]
    print()
    print(f"front-end time per 752x480 frame, one OpenCV thread, least of {passes} passes per frame")
    print(f"{'reobserve':>9} | {'median ms':>9} | {'p90 ms':>6} | {'mean ms':>7} | {'CPU median ms':>13} | "
          f"{'reobserve + map median ms':>25} | target 3 ms")
    for on in (False, True):
        runs = [run(frames, t_ns, T_WC, FrontendConfig(reobserve=on), hints) for _ in range(passes)]
        wall = np.min([r[1] for r in runs], axis=0)
        cpu = np.min([r[2] for r in runs], axis=0)
        stage = np.min([[f.stats.timing_ms.get("reobserve", 0.0) + f.stats.timing_ms.get("map", 0.0)
                         for f in r[0][1:]] for r in runs], axis=0)
        print(f"{'on' if on else 'off':>9} | {np.median(wall):9.2f} | {np.percentile(wall, 90):6.2f} | "
              f"{np.mean(wall):7.2f} | {np.median(cpu):13.2f} | {np.median(stage):25.2f} | "
              f"{'met' if np.median(wall) <= 3.0 else 'MISSED'}")


def euroc_texture_speed_table(seconds: float, seed: int, passes: int = 3) -> None:
    """Front-end CPU per frame, re-observation off and on, on the figure-eight in the room textured with the
    EuRoC V1_01 images, PNGs stored as EuRoC's (the sequence bench_pipeline.py --reobserve renders and
    caches), images decoded beforehand, the true camera pose per frame and gyro hints: per frame the least
    of `passes` runs of the thread's CPU time, one OpenCV thread, then the median over frames; and one more
    pass with re-observation on split by part (timed_parts) (docs/measurements/frontend_speed.md)."""
    from previo.datasets import load_euroc
    from previo.frontend import camera_rotation

    mav0 = os.path.join(CACHE, f"figure-eight_{seconds:g}_{seed}_euroc-texture_euroc-png", "mav0")
    if not os.path.isdir(mav0):
        print(f"no {mav0}: run `python bench/bench_pipeline.py --reobserve` first (it renders and caches it)")
        return
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        ds = load_euroc(mav0)
        frames = np.stack([ds.frames.image(i) for i in range(len(ds.frames.t_ns))])
        s = truth_trajectory(scenario("figure-eight", seed=seed, duration=seconds)).evaluate(
            (ds.frames.t_ns - ds.frames.t_ns[0]) * 1e-9)
        T_BC = np.asarray(ds.calibration.T_BC, float)
        T_WC = np.tile(np.eye(4), (len(frames), 1, 1))
        T_WC[:, :3, :3], T_WC[:, :3, 3] = s.R, s.p
        T_WC = T_WC @ T_BC
        hints = [None] + [camera_rotation(T_BC[:3, :3], a.T @ b) for a, b in pairwise(s.R)]
        print(f"front-end CPU per frame, figure-eight {seconds:g} s with EuRoC texture, true poses, one OpenCV "
              f"thread, least of {passes} passes per frame")
        print(f"{'reobserve':>9} | {'CPU median ms':>13} | {'mean ms':>7} | {'p90 ms':>6} | target 3 ms")
        for on in (False, True):
            cpu = np.min([run(frames, ds.frames.t_ns, T_WC, FrontendConfig(reobserve=on), hints)[2]
                          for _ in range(passes)], axis=0)
            print(f"{'on' if on else 'off':>9} | {np.median(cpu):13.2f} | {np.mean(cpu):7.2f} | "
                  f"{np.percentile(cpu, 90):6.2f} | {'met' if np.median(cpu) <= 3.0 else 'MISSED'}")
        parts = timed_parts(lambda: run(frames, ds.frames.t_ns, T_WC, FrontendConfig(reobserve=True), hints))
        print("re-observation on, thread CPU per frame by part (means over the frames of one more pass; the "
              "timers add to the whole): " + ", ".join(f"{k} {v / len(frames) * 1e3:.2f} ms" for k, v in parts.items()))
    finally:
        cv2.setNumThreads(threads)


def timed_parts(work) -> dict:
    """Thread CPU seconds spent in the front-end's parts while work() runs: the whole `process`, tracking
    (`_track`; of it the two KLT calls), the map search (`Reprojector.find`; of it the compiled search of
    the candidates (warps, templates, alignment, NCC: `search_map_points`), the candidates' selection and
    projection, the pyramid, the projection of the patches' neighbours) and the new map points at
    keyframes; each function timed around its calls, restored afterwards."""
    import previo.frontend.reproject as rp
    import previo.frontend.tracker as tr

    spots = [("whole process", tr.Frontend, "process"), ("tracking", tr.Frontend, "_track"),
             ("of it KLT", tr.cv2, "calcOpticalFlowPyrLK"), ("map search", rp.Reprojector, "find"),
             ("of it compiled search", rp, "search_map_points"), ("candidates", rp.Reprojector, "candidates"),
             ("pyramid", tr, "PyramidAtlas"), ("patch neighbours", rp, "neighbour_pixels"),
             ("new map points", tr.Frontend, "_add_map_points")]
    acc = {name: 0.0 for name, _, _ in spots}
    from thread_timers import patch_timer

    saved = [(owner, attr, getattr(owner, attr)) for _, owner, attr in spots]
    try:
        for name, owner, attr in spots:
            patch_timer(owner, attr, acc, name)
        work()
    finally:
        for owner, attr, f in saved:
            setattr(owner, attr, f)
    return acc


def motion_prior_table(seconds: float, seed: int) -> None:
    """KLT's initial guess from the gyro against sparse image alignment (re-observation on, true poses for
    the map): distance of the guesses from KLT's result (median over frames of the per-frame median),
    tracks continued and lost per frame, time of the prior and CPU per frame."""
    from previo.frontend import camera_rotation

    frames, t_ns, T_WC, _, R, _ = rendered("figure-eight", seconds, "procedural", seed)
    R_BC = Calibration.euroc_default().T_BC[:3, :3]
    hints = [None] + [camera_rotation(R_BC, a.T @ b) for a, b in pairwise(R)]
    print()
    print("KLT motion prior (figure-eight, procedural texture, re-observation on)")
    print(f"{'prior':>5} | {'guess error median px':>21} | {'p90 px':>6} | {'tracked':>7} | {'lost':>5} | "
          f"{'prior ms':>8} | {'CPU ms':>6}")
    for prior in ("gyro", "image"):
        out, _, cpu = run(frames, t_ns, T_WC, FrontendConfig(reobserve=True, motion_prior=prior), hints)
        st = [f.stats for f in out[1:]]
        e = np.array([s.prediction_px for s in st])
        print(f"{prior:>5} | {np.nanmedian(e):21.2f} | {np.nanpercentile(e, 90):6.2f} | "
              f"{np.mean([s.tracked for s in st]):7.1f} | {np.mean([s.lost_klt + s.rejected_fb for s in st]):5.2f} | "
              f"{np.median([s.timing_ms['prior'] for s in st]):8.2f} | {np.median(cpu):6.2f}")


def _trajectory(stamps: np.ndarray, xs: list):
    from previo.datasets.trajectory import Trajectory
    from previo.geometry.rotations import rot_to_quat

    return Trajectory(stamps, np.array([x.p for x in xs]), rot_to_quat(np.array([x.R for x in xs])))


def batch_ate(seconds: float, seed: int) -> None:
    """Final ATE of a whole-run batch solve (previo.backend.batch_problem + solve, landmark model, Cauchy
    loss) on the front-end's keyframe tracks with re-observation off and on. The recording: the
    figure-eight rendered with the simulator's IMU (previo.sim.render_dataset); the front-end gets the true
    camera pose; the initial keyframe states are the online estimate of `previo run` (re-observation off)
    on the same recording, the same for both runs."""
    import tempfile

    from previo.backend import KeyframeState, SolverOptions, batch_problem, solve
    from previo.datasets import load_euroc
    from previo.geometry.rotations import quat_to_rot
    from previo.eval import ate, load_trajectory
    from previo.frontend import camera_rotation
    from previo.pipeline import run_dataset
    from previo.sim.render_dataset import write_rendered_euroc

    sc = scenario("figure-eight", seed=seed, duration=seconds)
    root = os.path.join(CACHE, f"figure-eight_{seconds:g}_{seed}_euroc")
    mav0 = os.path.join(root, "mav0")
    if not os.path.isdir(mav0):
        write_rendered_euroc(sc, root)
    ds = load_euroc(mav0)
    with tempfile.TemporaryDirectory() as tmp:
        run_dataset(mav0, os.path.join(tmp, "run"))
        st = np.loadtxt(os.path.join(tmp, "run", "states.csv"), delimiter=",")
    gt = load_trajectory(os.path.join(mav0, "state_groundtruth_estimate0", "data.csv"))
    state_at = {int(r[0]): KeyframeState(quat_to_rot(r[4:8]), r[1:4], r[8:11], r[14:17], r[11:14]) for r in st}
    traj = truth_trajectory(sc)
    times = (ds.frames.t_ns - ds.frames.t_ns[0]) * 1e-9
    s = traj.evaluate(times)
    cal = ds.calibration
    T_BC = np.asarray(cal.T_BC, float)
    T_WC = np.tile(np.eye(4), (len(times), 1, 1))
    T_WC[:, :3, :3], T_WC[:, :3, 3] = s.R, s.p
    T_WC = T_WC @ T_BC
    hints = [None] + [camera_rotation(T_BC[:3, :3], a.T @ b) for a, b in pairwise(s.R)]
    P0 = np.diag([0.1**2, 0.1**2, 1e-6] + [1e-6] * 3 + [1.0] * 3 + [0.05**2] * 3 + [0.02**2] * 3)
    print()
    print(f"whole-run batch solve on figure-eight ({seconds:g} s, seed {seed}): keyframe tracks of the front-end"
          " (true camera poses), initial states from `previo run`")
    print(f"{'reobserve':>9} | {'keyframes':>9} | {'landmarks':>9} | {'obs of old landmarks %':>22} | "
          f"{'initial ATE m':>13} | {'batch ATE m':>11} | iterations")
    frames = [ds.frames.image(i) for i in range(len(times))]
    for on in (False, True):
        fe = Frontend(cal, FrontendConfig(reobserve=on))
        kf = []
        for img, t, T, h in zip(frames, ds.frames.t_ns, T_WC, hints):
            out = fe.process(int(t), img, h, pose=T)
            if out.is_keyframe and int(t) in state_at:
                kf.append((int(t), out.ids.copy(), out.normalized.copy()))
        first: dict[int, int] = {}
        n_old = n_all = 0
        for t, ids, _ in kf:
            for i in ids:
                first.setdefault(int(i), t)
                n_old += (t - first[int(i)]) > 10e9
            n_all += len(ids)
        init = [state_at[t] for t, _, _ in kf]
        p, stamps = batch_problem(cal.imu, T_BC, ds.imu.t_ns, ds.imu.acc, ds.imu.gyro, kf, init, P0,
                                  focal=float(cal.camera.intrinsics[0]), model="landmark", camera=cal.camera)
        o = SolverOptions()
        o.max_iterations = 50
        rep = solve(p, o)

        a0, a1 = ate(_trajectory(stamps, init), gt), ate(_trajectory(stamps, list(p.states)), gt)
        print(f"{'on' if on else 'off':>9} | {len(kf):9d} | {len(first):9d} | {100 * n_old / max(n_all, 1):22.1f} | "
              f"{a0.rmse:13.4f} | {a1.rmse:11.4f} | {rep.iterations}")
