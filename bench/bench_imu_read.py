"""What `previo run` does with the whole IMU file before its first pose (docs/pipeline.md, Data flow):
read it (datasets/csvio.py: plain rows by numpy's C reader, else the checked parser) and screen it
(pipeline/imu_screen.py: the local median only where a sample is far from its window's extremes), each
beside the way it replaced, in one process.

    python bench/bench_imu_read.py [IMU_CSV] [--passes 3]   (or: previo bench imu_read -- IMU_CSV)

IMU_CSV: default EuRoC V1_01's imu0/data.csv from ../shared/data (29k rows); the hour of `previo sim
long-run` is its mav0/imu0/data.csv (720k rows).

Each is run `passes` times; the table gives the median and the least wall time [s], and the ratio of the
replaced way's median to this one's (1.00 on the replaced way's own row). The two screens are checked to agree.
"""

from __future__ import annotations

import argparse
import pathlib
import statistics
import time

import numpy as np
from scipy.ndimage import median_filter

from previo.datasets import csvio, read_euroc_imu
from previo.pipeline import imu_screen

DEFAULT = pathlib.Path(__file__).resolve().parents[1].parent / "shared" / "data" / "euroc" / "V1_01_easy" / "mav0" / "imu0" / "data.csv"

def _every_median(x: np.ndarray, bound: float):
    """The screen's flags by the median of every window (what _beyond_local_median replaced)."""
    n = 2 * imu_screen.HALF_WINDOW + 1
    dev = np.abs(x - median_filter(x, size=(n, 1), mode="nearest")).max(axis=1)
    k = np.flatnonzero(dev > bound)
    return k, dev[k]


def _times(f, passes: int) -> list[float]:
    out = []
    for _ in range(passes):
        t = time.perf_counter()
        f()
        out.append(time.perf_counter() - t)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("imu_csv", nargs="?", default=str(DEFAULT))
    ap.add_argument("--passes", type=int, default=3)
    args = ap.parse_args()
    with csvio.progress_bars(False):
        imu = read_euroc_imu(args.imu_csv)
        plain = csvio._parse_plain
        rows = {"read: numpy C reader": _times(lambda: read_euroc_imu(args.imu_csv), args.passes)}
        csvio._parse_plain = lambda lines, ncol: None  # every chunk by the checked parser
        try:
            rows["read: checked parser only"] = _times(lambda: read_euroc_imu(args.imu_csv), args.passes)
        finally:
            csvio._parse_plain = plain
    for name, x, bound in (("acc", imu.acc, imu_screen.ACC_BOUND), ("gyro", imu.gyro, imu_screen.GYRO_BOUND)):
        a, b = imu_screen._beyond_local_median(x, bound), _every_median(x, bound)
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]), f"{name}: the screens disagree"
    x = np.ascontiguousarray(imu.acc)
    rows["screen acc: extremes, then medians"] = _times(lambda: imu_screen._beyond_local_median(x, 50.0), args.passes)
    rows["screen acc: median of every window"] = _times(lambda: _every_median(x, 50.0), args.passes)
    print(f"{len(imu)} IMU samples, {args.passes} passes")
    print(f"{'step':36s} {'median [s]':>10s} {'least [s]':>9s} {'ratio':>6s}")
    names = list(rows)
    for i, name in enumerate(names):
        ref = rows[names[i + 1]] if i % 2 == 0 else rows[name]
        ratio = statistics.median(ref) / statistics.median(rows[name])
        print(f"{name:36s} {statistics.median(rows[name]):10.2f} {min(rows[name]):9.2f} {ratio:6.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
