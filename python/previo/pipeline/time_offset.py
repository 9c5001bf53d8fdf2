"""Camera-IMU time offset check (docs/pipeline.md, Time offset): the rotation rate the feature tracks show
between consecutive frames (rotation-only Kabsch fit of the bearings seen in both) against the gyro's,
shifted by tau in [-MAX_S, MAX_S]; the tau of the best correlation of the two rate magnitudes is the offset
(a camera frame at t matches the IMU at t + tau). Detection only: the estimator does not use it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_S = 0.2  # offsets searched [s]
STEP_S = 0.001
SPAN_S = 60.0  # frames used: the first minute (bounded cost on long runs)
WARN_S = 0.025  # reported as an event beyond this (the correlation is flat within ~10 ms of its peak)


@dataclass
class TimeOffset:
    offset_s: float  # IMU time of a camera frame's instant minus its stamp
    correlation: float  # Pearson correlation of the rate magnitudes at that offset
    frames: int  # frame pairs used


def _bearings(xn: np.ndarray) -> np.ndarray:
    b = np.column_stack([xn, np.ones(len(xn))])
    return b / np.linalg.norm(b, axis=1, keepdims=True)


def _rotation_angle(b0: np.ndarray, b1: np.ndarray) -> float:
    """Angle of the rotation R minimizing sum |b1 - R b0|^2 (Kabsch)."""
    U, _, Vt = np.linalg.svd(b1.T @ b0)
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    return float(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)))


def visual_rates(tracks, min_common: int = 8) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t0_ns, t1_ns, rotation rate [rad/s]) of consecutive frame pairs within SPAN_S of the first frame."""
    t = tracks.frame_t_ns
    n = int(np.searchsorted(t, t[0] + int(SPAN_S * 1e9), side="right")) if len(t) else 0
    out = []
    for k in range(1, n):
        prev, cur = tracks[k - 1], tracks[k]
        _, i0, i1 = np.intersect1d(prev.ids, cur.ids, return_indices=True)
        ok = np.isfinite(prev.xn[i0]).all(axis=1) & np.isfinite(cur.xn[i1]).all(axis=1)
        if ok.sum() >= min_common:
            angle = _rotation_angle(_bearings(prev.xn[i0][ok]), _bearings(cur.xn[i1][ok]))
            out.append((int(t[k - 1]), int(t[k]), angle / ((t[k] - t[k - 1]) * 1e-9)))
    a = np.array(out, dtype=float).reshape(-1, 3)
    return a[:, 0].astype(np.int64), a[:, 1].astype(np.int64), a[:, 2]


def estimate_time_offset(imu, tracks) -> TimeOffset | None:
    """The offset of best correlation, or None when the tracks give too few frame pairs or no rotation."""
    t0, t1, rate = visual_rates(tracks)
    if len(rate) < 20 or np.std(rate) == 0:
        return None
    # the IMU over the frames' span and the offsets searched, not the whole stream (bounded memory)
    margin = int((MAX_S + 0.1) * 1e9)
    i0 = max(int(np.searchsorted(imu.t_ns, t0[0] - margin)) - 1, 0)
    i1 = int(np.searchsorted(imu.t_ns, t1[-1] + margin, side="right")) + 1
    t_ns, gyro = imu.t_ns[i0:i1], imu.gyro[i0:i1]
    ti = (t_ns - t_ns[0]) * 1e-9
    cum = np.vstack([np.zeros(3), np.cumsum(0.5 * (gyro[1:] + gyro[:-1]) * np.diff(ti)[:, None], axis=0)])
    a, b = (t0 - t_ns[0]) * 1e-9, (t1 - t_ns[0]) * 1e-9

    def score(tau: float) -> TimeOffset | None:
        lo, hi = a + tau, b + tau
        inside = (lo >= ti[0]) & (hi <= ti[-1])
        if inside.sum() < 20:
            return None
        d = np.stack([np.interp(hi[inside], ti, cum[:, j]) - np.interp(lo[inside], ti, cum[:, j]) for j in range(3)], 1)
        c = float(np.corrcoef(rate[inside], np.linalg.norm(d, axis=1) / (b - a)[inside])[0, 1])
        return TimeOffset(float(round(tau, 6)), c, int(inside.sum())) if np.isfinite(c) else None

    def best_of(taus) -> TimeOffset | None:
        found = [r for r in map(score, taus) if r is not None]
        return max(found, key=lambda r: r.correlation) if found else None

    coarse = best_of(np.arange(-MAX_S, MAX_S + 1e-9, 5 * STEP_S))  # then 1 ms steps around the best
    return None if coarse is None else best_of(coarse.offset_s + np.arange(-5, 6) * STEP_S)


def check_time_offset(imu, tracks, result, log) -> None:
    """Logs the estimated offset; beyond WARN_S also a `time_offset` event in result.events."""
    r = estimate_time_offset(imu, tracks)
    if r is None:
        log("time offset check: too few frame pairs with rotation to check the camera-IMU time offset")
        return
    msg = (f"camera frames match the IMU at {r.offset_s * 1e3:+.0f} ms (rotation-rate correlation {r.correlation:.2f} "
           f"over {r.frames} frame pairs)")
    log(f"time offset check: {msg}")
    if abs(r.offset_s) > WARN_S:
        t = int(tracks.frame_t_ns[0])
        result.events.append({"t_ns": t, "kind": "time_offset", "message": msg + ": the stamps are not synchronized"})
        log(f"warning: {msg}: the camera and IMU stamps are not synchronized (the estimator assumes they are)")
