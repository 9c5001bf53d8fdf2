"""The IMU stream before a run (docs/pipeline.md, IMU outliers and dropouts): implausible samples replaced,
short dropouts bridged. `prepare_imu` does both.

Implausible samples: a single accelerometer or gyro sample far from
its neighbours (a bit error, a spike of the driver) would enter every preintegration across it and take
the estimate with it (one 300 m/s^2 sample: 2.2 m of error). Each axis is compared with the median of the
samples around it; a sample beyond the bound whose two neighbours agree with each other (an isolated spike,
not a shock that lasts) is replaced by their mean, with an event."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from previo.datasets.imu import ImuData

HALF_WINDOW = 5  # the median of 2 * 5 + 1 samples (55 ms at 200 Hz): a short spike leaves it unchanged
# Bounds from the local median. Largest deviations measured on EuRoC (V1_01, V1_02, MH_04 IMU streams, the
# MH_04 landing included): 28.6 m/s^2 and 1.66 rad/s.
ACC_BOUND = 50.0  # m/s^2
GYRO_BOUND = 10.0  # rad/s


def _local_median(x: np.ndarray) -> np.ndarray:
    """Per axis, the median of x over [k - HALF_WINDOW, k + HALF_WINDOW] (edge-padded). In numpy: scipy's
    median_filter gives the same values (an odd window's median is one of its samples) but importing
    scipy.ndimage takes 0.16 s of every run."""
    pad = np.pad(x, ((HALF_WINDOW, HALF_WINDOW), (0, 0)), mode="edge")
    win = np.lib.stride_tricks.sliding_window_view(pad, 2 * HALF_WINDOW + 1, axis=0)  # (n, axes, window)
    return np.partition(win, HALF_WINDOW, axis=-1)[..., HALF_WINDOW]


def screen_imu(imu: ImuData, log: Callable[[str], None] | None = None) -> tuple[ImuData, list[dict]]:
    """(the stream with implausible samples replaced, one event dict per replaced sample); log(line) gets a
    summary line when there are any."""
    if len(imu) < 2 * HALF_WINDOW + 1:
        return imu, []
    acc, gyro = imu.acc.copy(), imu.gyro.copy()
    events: list[dict] = []
    for name, x, bound, unit in (("accelerometer", acc, ACC_BOUND, "m/s^2"), ("gyro", gyro, GYRO_BOUND, "rad/s")):
        dev = np.abs(x - _local_median(x)).max(axis=1)
        for k in np.flatnonzero(dev > bound):
            if 0 < k < len(x) - 1 and np.abs(x[k + 1] - x[k - 1]).max() > 0.5 * bound:
                continue  # the neighbours differ as much: motion, not a lone bad sample
            lo, hi = max(int(k) - 1, 0), min(int(k) + 1, len(x) - 1)
            bad = x[k].copy()
            x[k] = 0.5 * (x[lo] + x[hi]) if 0 < k < len(x) - 1 else x[hi if k == 0 else lo]
            msg = (f"{name} sample {np.round(bad, 3).tolist()} {unit} is {dev[k]:.1f} {unit} from its neighbours' "
                   f"median (> {bound:g}): replaced by their mean {np.round(x[k], 3).tolist()}")
            events.append({"t_ns": int(imu.t_ns[k]), "kind": "imu_outlier", "message": msg})
    if not events:
        return imu, []
    events.sort(key=lambda e: e["t_ns"])
    if log is not None:
        log(f"imu: {len(events)} implausible sample(s) replaced, first at t = {events[0]['t_ns']} ns: "
            f"{events[0]['message']}")
    return ImuData(imu.t_ns, gyro, acc), events


def bridge_short_gaps(imu: ImuData, max_gap_s: float, log: Callable[[str], None] | None = None
                      ) -> tuple[ImuData, list[dict]]:
    """Dropouts up to max_gap_s (tracking.max_imu_gap_s) filled with samples at the stream's median interval,
    linearly interpolated between the samples around the gap, with an `imu_bridged` event each; longer
    gaps are left for the pipeline to re-initialize over."""
    if len(imu) < 3:
        return imu, []
    d = np.diff(imu.t_ns)
    step = int(np.median(d))
    gaps = np.flatnonzero((d > 1.5 * step) & (d * 1e-9 <= max_gap_s))
    if not gaps.size:
        return imu, []
    fill = [np.arange(imu.t_ns[i] + step, imu.t_ns[i + 1] - step // 2, step, dtype=np.int64) for i in gaps]
    t = np.concatenate([imu.t_ns, *fill])
    t.sort(kind="stable")
    acc = np.stack([np.interp(t, imu.t_ns, imu.acc[:, j]) for j in range(3)], axis=1)
    gyro = np.stack([np.interp(t, imu.t_ns, imu.gyro[:, j]) for j in range(3)], axis=1)
    events = [{"t_ns": int(imu.t_ns[i]), "kind": "imu_bridged",
               "message": f"IMU dropout of {d[i] * 1e-9:.3f} s (<= max_imu_gap_s = {max_gap_s:g} s) bridged with "
                          f"{len(f)} interpolated samples"} for i, f in zip(gaps, fill)]
    if log is not None:
        log(f"imu: {len(events)} dropout(s) up to {max_gap_s:g} s bridged by interpolation, the longest "
            f"{d[gaps].max() * 1e-9:.3f} s")
    return ImuData(t, gyro, acc), events


def prepare_imu(imu: ImuData, max_gap_s: float, log: Callable[[str], None] | None = None
                ) -> tuple[ImuData, list[dict]]:
    """screen_imu, then bridge_short_gaps; the events of both in time order."""
    imu, outliers = screen_imu(imu, log)
    imu, bridged = bridge_short_gaps(imu, max_gap_s, log)
    return imu, sorted(outliers + bridged, key=lambda e: e["t_ns"])
