"""Camera synthesis: landmarks in a room, visibility, pixel noise, gross outliers and tracks that end and
start like a real tracker's; or bearings-only observations (Martinelli section VI.2). docs/sim.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from previo.datasets.camera import CameraModel
from previo.datasets.tracks import Landmarks, Tracks
from previo.geometry.rotations import so3_exp
from previo.sim.trajectory import ContinuousTrajectory

ROOM = (6.0, 6.0, 3.0)  # x, y extent centered on the origin; z from 0 (floor) to 3 m


def room_landmarks(rng: np.random.Generator, n_wall: int = 1200, n_free: int = 150,
                   room=ROOM, free_margin: float = 0.8) -> np.ndarray:
    """Points (n_wall + n_free, 3): uniformly on the four walls, floor and ceiling of the room (in
    proportion to their areas) and in the free space at least free_margin from the walls."""
    X, Y, Z = room
    areas = np.array([Y * Z, Y * Z, X * Z, X * Z, X * Y, X * Y])
    face = rng.choice(6, size=n_wall, p=areas / areas.sum())
    u = rng.random((n_wall, 3))
    P = np.column_stack([(u[:, 0] - 0.5) * X, (u[:, 1] - 0.5) * Y, u[:, 2] * Z])
    P[face == 0, 0], P[face == 1, 0] = -X / 2, X / 2
    P[face == 2, 1], P[face == 3, 1] = -Y / 2, Y / 2
    P[face == 4, 2], P[face == 5, 2] = 0.0, Z
    m = free_margin
    F = np.column_stack([rng.uniform(-X / 2 + m, X / 2 - m, n_free), rng.uniform(-Y / 2 + m, Y / 2 - m, n_free),
                         rng.uniform(m, Z - m, n_free)])
    return np.vstack([P, F])


@dataclass
class VisionConfig:
    """camera model (resolution None = no field-of-view limit, only in front), T_BC, pixel noise sigma
    [px], gross outlier fraction (observation replaced by a uniform pixel), tracker limits (max features
    per frame, mean track length in frames: each frame a track is lost with probability 1/mean), depth
    range [m]. bearing_sigma [rad]: bearings-only mode (all points observed in every direction, no
    pixels, the bearing perturbed by a rotation of N(0, sigma^2) about each axis normal to it)."""

    camera: CameraModel
    T_BC: np.ndarray
    pixel_sigma: float = 1.0
    outlier_fraction: float = 0.0
    max_features: int = 150
    mean_track_length: float = 40.0
    depth_range: tuple = (0.2, 15.0)
    border_px: float = 2.0
    bearing_sigma: float | None = None


def _max_radius(cam: CameraModel) -> float:
    """Largest normalized radius |x_n| seen by the image (undistorted border pixels); points farther out
    that land in the image do so only beyond the fold of a strong radial distortion. Infinite when the
    image sees rays at 90 deg or more (a fisheye)."""
    assert cam.resolution is not None
    w, h = cam.resolution
    u = np.linspace(0, w - 1, 64)
    v = np.linspace(0, h - 1, 48)
    border = np.vstack([np.column_stack([u, np.zeros_like(u)]), np.column_stack([u, np.full_like(u, h - 1)]),
                        np.column_stack([np.zeros_like(v), v]), np.column_stack([np.full_like(v, w - 1), v])])
    r = np.linalg.norm(cam.pixel_to_normalized(border), axis=1)
    return float(np.inf if np.isnan(r).any() else r.max())


def _visibility(cfg: VisionConfig, P_C: np.ndarray, r_max: float) -> np.ndarray:
    """Mask (..., P) of the camera-frame points (..., P, 3) the camera sees (all, in bearings-only mode)."""
    if cfg.bearing_sigma is not None:
        return np.ones(P_C.shape[:-1], bool)
    z = P_C[..., 2]
    front = (z > cfg.depth_range[0]) & (np.einsum("...i,...i", P_C, P_C) < cfg.depth_range[1] ** 2)
    xn = P_C[..., :2] / np.where(front, z, 1.0)[..., None]
    vis = front & (np.einsum("...i,...i", xn, xn) <= (1.05 * r_max) ** 2)
    uv = cfg.camera.normalized_to_pixel(xn[vis])
    vis[vis] = cfg.camera.in_image(uv, cfg.border_px)
    return vis


def simulate_tracks(traj: ContinuousTrajectory, frame_t_ns: np.ndarray, t0_ns: int, points_W: np.ndarray,
                    cfg: VisionConfig, rng: np.random.Generator, noise: bool = True,
                    progress: bool = False, chunk: int = 200, chunk_obs: int = 500_000) -> tuple[Tracks, Landmarks]:
    """Observations of points_W from the camera at frame_t_ns (trajectory time (t - t0_ns) * 1e-9).

    Tracker model: a track ends when its point leaves the view or, at random, with probability
    1/mean_track_length per frame; when fewer than max_features tracks are alive, visible untracked points
    are picked at random to start new tracks (a point lost one frame can be re-detected from the next one,
    under a new track id). Noise: Gaussian pixel noise and a fraction of gross outliers (pixels uniform in
    the image), or the bearing noise of bearings-only mode."""
    frame_t_ns = np.asarray(frame_t_ns, dtype=np.int64)
    F = frame_t_ns.shape[0]
    st = traj.evaluate((frame_t_ns - t0_ns) * 1e-9)
    R_BC, t_BC = cfg.T_BC[:3, :3], cfg.T_BC[:3, 3]
    R_WC = st.R @ R_BC
    p_WC = st.p + st.R @ t_BC
    cam = cfg.camera
    r_max = _max_radius(cam) if cfg.bearing_sigma is None and cam.resolution is not None else np.inf
    P = points_W.shape[0]
    track_of = np.full(P, -1, np.int64)  # alive track id per point
    lost_now = np.zeros(P, bool)
    next_id = 0
    obs_f, obs_p, obs_id, lm_track, lm_point = [], [], [], [], []
    for c0 in tqdm(range(0, F, chunk), desc="camera", unit="chunk", disable=not progress, leave=False):
        c1 = min(F, c0 + chunk)
        # P_C[f, i] = R_WC[f]^T (p_i - p_WC[f])
        P_C = (points_W[None, :, :] - p_WC[c0:c1, None, :]) @ R_WC[c0:c1]
        vis_chunk = _visibility(cfg, P_C, r_max)
        for f in range(c0, c1):
            vis = vis_chunk[f - c0]
            alive = track_of >= 0
            ended = alive & (~vis | (rng.random(P) < 1.0 / cfg.mean_track_length))
            track_of[ended] = -1
            alive &= ~ended
            free = cfg.max_features - int(alive.sum())
            if free > 0:
                cand = np.nonzero(vis & ~alive & ~lost_now)[0]
                if cand.size:
                    new = rng.choice(cand, size=min(free, cand.size), replace=False)
                    track_of[new] = np.arange(next_id, next_id + new.size)
                    lm_track.append(track_of[new].copy())
                    lm_point.append(new)
                    next_id += new.size
                    alive[new] = True
            lost_now = ended
            idx = np.nonzero(alive)[0]
            idx = idx[np.argsort(track_of[idx])]  # (frame, track id) order, as Tracks keeps it
            obs_f.append(np.full(idx.size, f))
            obs_p.append(idx)
            obs_id.append(track_of[idx])
    cat = (lambda xs, dtype: np.concatenate(xs).astype(dtype) if xs else np.zeros(0, dtype))
    fr, pt, tid = cat(obs_f, np.int64), cat(obs_p, np.int64), cat(obs_id, np.int64)
    parts = [_observe(cfg, np.zeros((0, 3)), rng, noise)]
    for a in range(0, fr.shape[0], chunk_obs):  # bounded memory on hour-long runs
        fa, pa = fr[a:a + chunk_obs], pt[a:a + chunk_obs]
        P_C = ((points_W[pa] - p_WC[fa])[:, None, :] @ R_WC[fa])[:, 0, :]  # R_WC^T (p - p_WC)
        parts.append(_observe(cfg, P_C, rng, noise))
    xn, uv, outl, b = (np.concatenate([p[k] for p in parts]) for k in range(4))
    tracks = Tracks(frame_t_ns, fr, tid, xn, uv, outl, b)
    tids, pids = cat(lm_track, np.int64), cat(lm_point, np.int64)
    return tracks, Landmarks(tids, pids, points_W[pids])


def _observe(cfg: VisionConfig, P_C: np.ndarray, rng: np.random.Generator, noise: bool):
    """(xn, uv, outlier, bearing) of camera-frame points P_C (M, 3) with the configured noise."""
    cam = cfg.camera
    M = P_C.shape[0]
    outl = np.zeros(M, bool)
    if cfg.bearing_sigma is not None:
        b = P_C / np.linalg.norm(P_C, axis=1, keepdims=True)
        if noise and cfg.bearing_sigma > 0:
            # rotation by a vector of N(0, sigma^2) components normal to b
            e = rng.standard_normal((M, 3)) * cfg.bearing_sigma
            e -= np.sum(e * b, axis=1, keepdims=True) * b
            b = np.einsum("nij,nj->ni", so3_exp(e), b)
        uv = np.full((M, 2), np.nan)
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = np.where(b[:, 2:3] > 0, b[:, :2] / b[:, 2:3], np.nan)
        return xn, uv, outl, b
    xn_true = P_C[:, :2] / P_C[:, 2:3]
    uv = cam.normalized_to_pixel(xn_true)
    if noise:
        uv += cfg.pixel_sigma * rng.standard_normal(uv.shape)
        outl = np.less(rng.random(M), cfg.outlier_fraction)
        if outl.any() and cam.resolution is not None:
            w, h = cam.resolution
            uv[outl] = rng.uniform([0, 0], [w - 1, h - 1], size=(int(outl.sum()), 2))
    # Newton from the true point (one pixel away) for inliers, from the distorted point for outliers
    fx, fy, cx, cy = cam.intrinsics
    xd = np.column_stack([(uv[:, 0] - cx) / fx, (uv[:, 1] - cy) / fy])
    xn = cam.pixel_to_normalized(uv, x0=np.where(outl[:, None], xd, xn_true))
    b = np.hstack([xn, np.ones((M, 1))])
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    return xn, uv, outl, b
