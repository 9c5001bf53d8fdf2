"""Trajectories in memory (`Trajectory`: an estimate, or the ground truth as one of them) and their files:
EuRoC state_groundtruth_estimate0/data.csv (`t_ns, p, q_wxyz, v, b_w, b_a`) and TUM (`t x y z qx qy qz
qw`, time in seconds; read and written exactly through integer nanoseconds)."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from previo.datasets.csvio import WRITE_ROWS, read_table, read_text, write_table
from previo.datasets.errors import DatasetError, short_repr
from previo.geometry.rotations import quat_to_rot, slerp

EUROC_GT_FIELDS = ["timestamp", "p_x", "p_y", "p_z", "q_w", "q_x", "q_y", "q_z", "v_x", "v_y", "v_z",
                   "b_w_x", "b_w_y", "b_w_z", "b_a_x", "b_a_y", "b_a_z"]
EUROC_GT_HEADER = (
    "timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
    "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], "
    "b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]"
)


@dataclass
class Trajectory:
    """A sampled trajectory, an estimate's or the ground truth's (docs/conventions.md): t_ns int64 (N,) increasing; p (N,3) p_WB; q (N,4) Hamilton (w,x,y,z) of R_WB; v (N,3) world
    velocity, b_g (N,3), b_a (N,3) biases (each None when the source has none)."""

    t_ns: np.ndarray
    p: np.ndarray
    q: np.ndarray
    v: np.ndarray | None = None
    b_g: np.ndarray | None = None
    b_a: np.ndarray | None = None

    def __post_init__(self):
        self.t_ns = np.asarray(self.t_ns, dtype=np.int64)
        self.p = np.asarray(self.p, dtype=float).reshape(-1, 3)
        self.q = np.asarray(self.q, dtype=float).reshape(-1, 4)
        for name in ("v", "b_g", "b_a"):
            if getattr(self, name) is not None:
                setattr(self, name, np.asarray(getattr(self, name), dtype=float).reshape(-1, 3))
        n = self.t_ns.shape[0]
        if any(x is not None and x.shape[0] != n for x in (self.p, self.q, self.v, self.b_g, self.b_a)):
            raise ValueError("Trajectory: all arrays need the same number of rows as t_ns")

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @property
    def R(self) -> np.ndarray:
        """R_WB (N, 3, 3)."""
        return quat_to_rot(self.q)

    @property
    def duration(self) -> float:
        return float((self.t_ns[-1] - self.t_ns[0]) * 1e-9) if len(self) else 0.0

    def interpolate(self, t_ns) -> Trajectory:
        """Values at the times t_ns: linear in p, v and the biases, slerp in q. Times must lie within
        [t_ns[0], t_ns[-1]] (ValueError otherwise)."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        if len(self) == 0 or t.min() < self.t_ns[0] or t.max() > self.t_ns[-1]:
            raise ValueError(f"interpolation times [{t.min()}, {t.max()}] ns outside the ground truth "
                             f"[{self.t_ns[0] if len(self) else '-'}, {self.t_ns[-1] if len(self) else '-'}] ns")
        i1 = np.clip(np.searchsorted(self.t_ns, t, side="left"), 1, max(len(self) - 1, 1))
        i0 = i1 - 1
        if len(self) == 1:
            i0 = i1 = np.zeros_like(t)
        span = (self.t_ns[i1] - self.t_ns[i0]).astype(float)
        s = np.where(span > 0, (t - self.t_ns[i0]).astype(float) / np.where(span > 0, span, 1.0), 0.0)

        def lin(x):
            return None if x is None else x[i0] + s[:, None] * (x[i1] - x[i0])

        return Trajectory(t, lin(self.p), slerp(self.q[i0], self.q[i1], s), lin(self.v), lin(self.b_g), lin(self.b_a))


def read_euroc_groundtruth(path) -> Trajectory:
    """EuRoC state_groundtruth_estimate0/data.csv (17 columns; also the OpenVINS-corrected files)."""
    t, x, lines = read_table(path, EUROC_GT_FIELDS)
    _check_increasing(t, lines, path)
    qn = np.linalg.norm(x[:, 3:7], axis=1)
    bad = np.abs(qn - 1) > 1e-3
    if bad.any():
        i = int(np.argmax(bad))
        raise DatasetError(path, f"quaternion norm {qn[i]:.6f} is not 1", line=int(lines[i]), field="q_w")
    return Trajectory(t, x[:, 0:3], x[:, 3:7], x[:, 7:10], x[:, 10:13], x[:, 13:16])


def write_euroc_groundtruth(path, gt: Trajectory) -> None:
    n = len(gt)
    z = np.full((n, 3), np.nan)
    cols = [gt.p, gt.q, z if gt.v is None else gt.v, z if gt.b_g is None else gt.b_g, z if gt.b_a is None else gt.b_a]
    write_table(path, EUROC_GT_HEADER, gt.t_ns, np.hstack(cols))


def _check_increasing(t, lines, path):
    d = np.diff(t)
    if (d <= 0).any():
        i = int(np.argmax(d <= 0)) + 1
        kind = "duplicate" if d[i - 1] == 0 else "non-monotonic"
        raise DatasetError(path, f"{kind} timestamp {t[i]} (previous {t[i - 1]})", line=int(lines[i]), field="timestamp")


STAMP_RANGE = "out of range (a stamp must fit int64 nanoseconds: |t| < 9.2e9 s)"


def _seconds_to_ns(s: str) -> int:
    """Exact decimal seconds -> int ns (float64 cannot hold epoch times to the nanosecond). ValueError for
    text that is no number, OverflowError(STAMP_RANGE) for one beyond int64 ns."""
    ns = _decimal_seconds_to_ns(s.strip())
    if not -(2**63) <= ns < 2**63:
        raise OverflowError(STAMP_RANGE)
    return ns


def _decimal_seconds_to_ns(s: str) -> int:
    if "e" in s.lower():
        v = float(s) * 1e9
        if not np.isfinite(v):
            raise OverflowError(STAMP_RANGE) if np.isinf(v) else ValueError(s)
        return round(v)
    neg = s.startswith("-")
    s = s.lstrip("+-")
    whole, _, frac = s.partition(".")
    if not (whole or frac) or not (whole.isdigit() or whole == "") or not (frac.isdigit() or frac == ""):
        raise ValueError(s)
    frac = (frac + "000000000")[:10]
    ns = int(whole or "0") * 1_000_000_000 + int(frac[:9]) + (1 if int(frac[9]) >= 5 else 0)
    return -ns if neg else ns


def ns_to_seconds_text(t_ns: int) -> str:
    t = int(t_ns)
    sign = "-" if t < 0 else ""
    t = abs(t)
    return f"{sign}{t // 1_000_000_000}.{t % 1_000_000_000:09d}"


TUM_FIELDS = ["timestamp", "x", "y", "z", "qx", "qy", "qz", "qw"]


def read_tum(path) -> Trajectory:
    """TUM trajectory `t x y z qx qy qz qw` (space separated, '#' comments; t in seconds)."""
    text = read_text(path)
    stamps: list[int] = []
    vals: list[list[float]] = []
    lines: list[int] = []
    for num, ln in enumerate(text.splitlines(), start=1):
        s = ln.strip()
        if not s or s.startswith("#"):
            continue
        parts = s.replace(",", " ").split()
        if len(parts) != 8:
            raise DatasetError(path, f"expected 8 values (t x y z qx qy qz qw), found {len(parts)}"
                               + (" (truncated line)" if len(parts) < 8 else ""), line=num,
                               field=TUM_FIELDS[len(parts)] if len(parts) < 8 else None)
        try:
            stamps.append(_seconds_to_ns(parts[0]))
        except ValueError:
            raise DatasetError(path, f"not a time in seconds: '{short_repr(parts[0])[1:-1]}'", line=num,
                               field="timestamp") from None
        except OverflowError as e:
            raise DatasetError(path, f"time '{short_repr(parts[0])[1:-1]}' s is {e}", line=num,
                               field="timestamp") from None
        row: list[float] = []
        for j, c in enumerate(parts[1:]):
            try:
                val = float(c)
            except ValueError:
                raise DatasetError(path, f"not a number: {short_repr(c)}", line=num, field=TUM_FIELDS[j + 1]) from None
            if not np.isfinite(val):
                raise DatasetError(path, f"value is not finite: {short_repr(c)}", line=num, field=TUM_FIELDS[j + 1])
            row.append(val)
        vals.append(row)
        lines.append(num)
    if not stamps:
        raise DatasetError(path, "no data rows")
    t = np.array(stamps, dtype=np.int64)
    _check_increasing(t, np.array(lines), path)
    x = np.array(vals)
    return Trajectory(t, x[:, 0:3], x[:, [6, 3, 4, 5]])


def write_tum(path, gt: Trajectory) -> None:
    """TUM file of gt (time text from integer ns, so read_tum(write_tum(gt)) is exact)."""
    os.makedirs(os.path.dirname(os.fspath(path)) or ".", exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write("# timestamp tx ty tz qx qy qz qw\n")
        for a in range(0, len(gt.t_ns), WRITE_ROWS):  # the text of WRITE_ROWS rows at a time (bounded memory)
            rows = slice(a, a + WRITE_ROWS)
            pq = np.hstack([gt.p[rows], gt.q[rows][:, [1, 2, 3, 0]]]).astype(str)
            f.writelines(ns_to_seconds_text(t) + " " + " ".join(r) + "\n"
                         for t, r in zip(gt.t_ns[rows].tolist(), pq.tolist()))
