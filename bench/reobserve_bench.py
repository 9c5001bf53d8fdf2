"""Re-observation of old landmarks (`python bench/bench_frontend.py --reobserve`; docs/frontend.md,
Re-observation): the figure-eight scenario (12 s loops past the same walls) rendered in the default room,
with procedural texture and with a repeated one (one 240 x 240 texel tile, 1.2 m, on every face), tracked
with the true camera pose per frame, with re-observation off and on.

Per run: the share of observations of landmarks first seen more than 10 s earlier; their pixel error
against rendered truth (each landmark anchored at the surface point of its first observation; an
observation whose anchor is out of view counts as an error beyond 3 px); re-identifications (an id seen
again after frames without it) and the wrong ones (more than 3 px from its anchor's projection: an old id
put on a different 3D point); front-end time per frame (median over frames, one OpenCV thread).
Renders are cached as .npy under $PREVIO_RENDER_CACHE (default /tmp/previo_render_cache).
"""

from __future__ import annotations

import os
import time

import cv2
import numpy as np
from previo.datasets.calibration import Calibration
from previo.frontend import Frontend, FrontendConfig
from previo.sim.render import Renderer, Room, RoomTexture, procedural_face, render_frames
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
    out, wall = [], []
    for img, t, T, h in zip(frames, t_ns, T_WC, hints):
        w0 = time.perf_counter()
        out.append(fe.process(int(t), img, h, pose=T))
        wall.append(time.perf_counter() - w0)
    return out, np.array(wall[1:]) * 1e3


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


def reobserve_tables(seconds: float, seed: int) -> None:
    from previo.frontend import camera_rotation

    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    print(f"re-observation on figure-eight ({seconds:g} s, 752x480, 20 Hz, seed {seed}), true camera poses, gyro hints;"
          " old = first seen > 10 s earlier; one OpenCV thread")
    print(f"{'texture':>10} | {'reobserve':>9} | {'old obs %':>9} | {'old median px':>13} | {'old p95 px':>10} | "
          f"{'old > 3 px %':>12} | {'re-ids':>6} | {'wrong':>5} | {'ms median':>9} | {'ms p90':>6} | reobserve ms")
    try:
        for kind in ("procedural", "repeated"):
            frames, t_ns, T_WC, renderer, R, p = rendered("figure-eight", seconds, kind, seed)
            R_BC = Calibration.euroc_default().T_BC[:3, :3]
            hints = [None] + [camera_rotation(R_BC, a.T @ b) for a, b in zip(R[:-1], R[1:])]
            for on in (False, True):
                out, ms = run(frames, t_ns, T_WC, FrontendConfig(reobserve=on), hints)
                m = metrics(out, t_ns, renderer, R, p)
                rms = np.median([f.stats.timing_ms.get("reobserve", 0.0) + f.stats.timing_ms.get("map", 0.0)
                                 for f in out[1:]])
                print(f"{kind:>10} | {'on' if on else 'off':>9} | {100 * m['share_old']:9.2f} | {m['median']:13.3f} | "
                      f"{m['p95']:10.2f} | {100 * m['over3']:12.2f} | {m['reid']:6d} | {m['wrong']:5d} | "
                      f"{np.median(ms):9.2f} | {np.percentile(ms, 90):6.2f} | {rms:.2f}")
    finally:
        cv2.setNumThreads(threads)
