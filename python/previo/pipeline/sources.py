"""Frame sources of the pipeline: camera images through the front-end, or feature tracks used directly
(a track file, a simulated dataset). Both yield `FrameInput`s in time order."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import cv2
import numpy as np

from previo.frontend import Frontend, body_rotation, camera_rotation


@dataclass
class FrameInput:
    t_ns: int
    ids: np.ndarray  # (N,) int64 landmark / track ids
    xn: np.ndarray  # (N, 2) undistorted normalized coordinates
    keyframe: bool  # the source's keyframe decision
    frontend_ms: float = float("nan")  # front-end time (NaN when the tracks come from a file)
    load_ms: float = float("nan")  # image reading and decoding
    flags: tuple = ()  # front-end flags: "black", "frozen", "gap", "reset"


def frame_range(t_ns: np.ndarray, start_s: float, end_s: float) -> np.ndarray:
    """Indices of the frames within [start_s, end_s] s after the first (end_s 0: to the end)."""
    rel = (np.asarray(t_ns, np.int64) - t_ns[0]) * 1e-9 if len(t_ns) else np.zeros(0)
    keep = rel >= start_s - 1e-9
    if end_s > 0:
        keep &= rel <= end_s + 1e-9
    return np.flatnonzero(keep)


def track_source(tracks, keyframe_every: int, start_s: float = 0.0, end_s: float = 0.0) -> Iterator[FrameInput]:
    """Frames of a previo.datasets.Tracks; every keyframe_every-th frame (of those in range) is a keyframe.
    Observations with a non-finite coordinate (bearings pointing backwards) are dropped."""
    for k, i in enumerate(frame_range(tracks.frame_t_ns, start_s, end_s)):
        f = tracks[int(i)]
        ok = np.isfinite(f.xn).all(axis=1)
        yield FrameInput(int(f.t_ns), np.ascontiguousarray(f.ids[ok], np.int64), np.ascontiguousarray(f.xn[ok], float),
                         k % keyframe_every == 0)


def image_source(frames, calibration, imu, config, bias_gyro: Callable[[], np.ndarray], start_s: float = 0.0,
                 end_s: float = 0.0, prefetch: bool = True,
                 camera_pose: Callable[[int], np.ndarray | None] | None = None) -> Iterator[FrameInput]:
    """Frames of a previo.datasets.Frames with images through previo.frontend.Frontend, with the gyro
    rotation since the previous frame as the rotation hint (bias_gyro(): the current estimate) and, when
    the front-end re-observes old landmarks, camera_pose(t_ns) (T_WC or None: the online estimate) as
    its pose."""
    fe = Frontend(calibration, config)
    poses = camera_pose if camera_pose is not None and fe.cfg.reobserve else (lambda t: None)
    R_BC = np.asarray(calibration.T_BC, float)[:3, :3]
    prev = None
    idx = [int(i) for i in frame_range(frames.t_ns, start_s, end_s)]
    # With prefetch, the next image is decoded in a worker thread (OpenCV releases the GIL) while this
    # one is tracked; load_ms is then the time spent waiting for it.
    pool = ThreadPoolExecutor(max_workers=1) if prefetch else None
    pending = pool.submit(frames.image, idx[0]) if pool is not None and idx else None
    # OpenCV on one thread while the front-end runs (restored after): its worker threads cost 1.3 ms
    # more CPU per frame for the same wall time on this 2-core machine (docs/pipeline.md, Speed).
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        for k, i in enumerate(idx):
            t = int(frames.t_ns[i])
            start = time.perf_counter()
            if pool is not None and pending is not None:
                image = pending.result()
                if k + 1 < len(idx):
                    pending = pool.submit(frames.image, idx[k + 1])
            else:
                image = frames.image(i)
            loaded = time.perf_counter()
            hint = None
            if prev is not None and imu.t_ns[0] <= prev and imu.t_ns[-1] >= t:
                hint = camera_rotation(R_BC, body_rotation(imu.t_ns, imu.gyro, prev, t, bias_gyro()))
            out = fe.process(t, image, hint, pose=poses(t))
            done = time.perf_counter()
            prev = t
            yield FrameInput(t, out.ids, out.normalized, out.is_keyframe, (done - loaded) * 1e3, (loaded - start) * 1e3,
                             tuple(out.stats.flags))
    finally:
        cv2.setNumThreads(threads)
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
