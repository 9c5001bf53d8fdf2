"""IMU samples in memory (`ImuData`) and the EuRoC imu0/data.csv reader and writer.

A sample (acc, gyro) at t_k is held over [t_k, t_k+1) (zero-order hold, Forster eq. 24; conventions.md).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from previo.datasets.csvio import read_table, write_table
from previo.datasets.errors import DatasetError, DatasetWarning

EUROC_IMU_FIELDS = ["timestamp", "w_x", "w_y", "w_z", "a_x", "a_y", "a_z"]
EUROC_IMU_HEADER = (
    "timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]"
)

# Unit checks (docs/datasets.md): no MEMS gyro in this field measures beyond 2000 deg/s = 34.9 rad/s, so a
# larger reading means deg/s; a median |acc| far below g means the accelerometer is in units of g.
MAX_GYRO_RAD_S = 35.0
ACC_IN_G_RANGE = (0.5, 2.0)


@dataclass
class ImuData:
    """t_ns int64 (N,), strictly increasing; gyro (N, 3) [rad/s]; acc (N, 3) [m/s^2] (specific force)."""

    t_ns: np.ndarray
    gyro: np.ndarray
    acc: np.ndarray

    def __post_init__(self):
        self.t_ns = np.asarray(self.t_ns, dtype=np.int64)
        self.gyro = np.asarray(self.gyro, dtype=float).reshape(-1, 3)
        self.acc = np.asarray(self.acc, dtype=float).reshape(-1, 3)
        n = self.t_ns.shape[0]
        if self.t_ns.ndim != 1 or self.gyro.shape[0] != n or self.acc.shape[0] != n:
            raise ValueError(f"ImuData: t_ns (N,), gyro (N,3), acc (N,3) must agree, got "
                             f"{self.t_ns.shape}, {self.gyro.shape}, {self.acc.shape}")

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @property
    def dt(self) -> np.ndarray:
        """Sample intervals [s], (N-1,)."""
        return np.diff(self.t_ns) * 1e-9

    @property
    def duration(self) -> float:
        return float((self.t_ns[-1] - self.t_ns[0]) * 1e-9) if len(self) else 0.0

    @property
    def rate_hz(self) -> float:
        """1 / median interval."""
        return float(1.0 / np.median(self.dt)) if len(self) > 1 else float("nan")

    def gaps(self, factor: float = 1.5) -> list[tuple[int, float]]:
        """(t_ns before the gap, gap length [s]) for every interval longer than factor x the median."""
        dt = self.dt
        if dt.size == 0:
            return []
        idx = np.nonzero(dt > factor * np.median(dt))[0]
        return [(int(self.t_ns[i]), float(dt[i])) for i in idx]

    def slice(self, t0_ns: int, t1_ns: int) -> ImuData:
        """Samples with t0_ns <= t < t1_ns."""
        m = (self.t_ns >= t0_ns) & (self.t_ns < t1_ns)
        return ImuData(self.t_ns[m], self.gyro[m], self.acc[m])


def check_imu(imu: ImuData, path, lines=None) -> ImuData:
    """Checks timestamps and units of a stream read from `path` (lines: the file line of each row).

    Exact duplicate rows (same stamp, same values) are dropped with a DatasetWarning; a repeated stamp
    with different values, a stamp going backwards, gyro values beyond 35 rad/s (deg/s) or a median
    |acc| of 0.5-2 (units of g) raise DatasetError naming the line and field."""
    lines = np.arange(1, len(imu) + 1) if lines is None else np.asarray(lines)
    if len(imu) < 2:
        raise DatasetError(path, f"{len(imu)} IMU sample(s): a stream needs at least 2 (the rate and every "
                           "preintegration come from intervals)", line=int(lines[0]) if len(imu) else None)
    t = imu.t_ns
    d = np.diff(t)
    dup = np.nonzero(d == 0)[0]
    if dup.size:
        same = np.all(imu.gyro[dup] == imu.gyro[dup + 1], axis=1) & np.all(imu.acc[dup] == imu.acc[dup + 1], axis=1)
        if not same.all():
            i = dup[np.argmin(same)] + 1
            raise DatasetError(path, f"duplicate timestamp {t[i]} with different values (previous row: line "
                               f"{lines[i - 1]})", line=int(lines[i]), field="timestamp")
        warnings.warn(f"{path}: dropped {dup.size} exact duplicate IMU row(s), first at line {lines[dup[0] + 1]}",
                      DatasetWarning, stacklevel=3)
        keep = np.ones(len(imu), bool)
        keep[dup + 1] = False
        imu = ImuData(t[keep], imu.gyro[keep], imu.acc[keep])
        lines = lines[keep]
        d = np.diff(imu.t_ns)
    back = np.nonzero(d < 0)[0]
    if back.size:
        i = back[0] + 1
        raise DatasetError(path, f"timestamp {imu.t_ns[i]} is before the previous one {imu.t_ns[i - 1]} "
                           "(non-monotonic)", line=int(lines[i]), field="timestamp")
    if len(imu):
        g = np.abs(imu.gyro)
        if g.max() > MAX_GYRO_RAD_S:
            i, j = np.unravel_index(np.argmax(g), g.shape)
            raise DatasetError(path, f"gyro reading {imu.gyro[i, j]:.4g} exceeds {MAX_GYRO_RAD_S} rad/s: the "
                               "gyroscope looks like it is in deg/s (expected rad/s)", line=int(lines[i]),
                               field=EUROC_IMU_FIELDS[1 + j])
        med = float(np.median(np.linalg.norm(imu.acc, axis=1)))
        if ACC_IN_G_RANGE[0] < med < ACC_IN_G_RANGE[1]:
            raise DatasetError(path, f"median |acc| is {med:.3f}: the accelerometer looks like it is in g "
                               "(expected m/s^2, |acc| ~ 9.81 at rest)", field="a_x")
    return imu


def read_euroc_imu(path) -> ImuData:
    """EuRoC imu0/data.csv: `t_ns, wx, wy, wz, ax, ay, az` (gyro first), checked by check_imu."""
    t, v, lines = read_table(path, EUROC_IMU_FIELDS)
    return check_imu(ImuData(t, v[:, 0:3], v[:, 3:6]), path, lines)


def write_euroc_imu(path, imu: ImuData) -> None:
    write_table(path, EUROC_IMU_HEADER, imu.t_ns, np.hstack([imu.gyro, imu.acc]))
