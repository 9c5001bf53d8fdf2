"""Trajectory error metrics, computed with evo (https://github.com/MichaelGrupp/evo).

- ATE: estimate and reference associated by nearest timestamp (within `max_diff`), optionally cropped
  to a window of seconds after the reference's first stamp, aligned on that window (se3: rotation +
  translation, Umeyama; sim3: with scale; posyaw: translation + yaw only, the 4-DoF gauge of VIO), then
  the RMSE/mean/median/max of the position errors.
- RPE: relative translation error over segments of given path length (Forster et al. Fig. 7 uses
  {10, 40, 90, 160, 250, 360} m; `fig7_segment_lengths` scales that progression to a sequence).
Trajectories in memory are previo.datasets.Trajectory (t_ns, p, q wxyz); files are TUM or EuRoC csv.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass, field

import numpy as np

from previo.datasets import Trajectory, read_euroc_groundtruth, read_tum
from previo.geometry.rotations import quat_to_rot, rot_to_quat

ALIGNMENTS = ("se3", "sim3", "posyaw", "none")


def load_trajectory(path) -> Trajectory:
    """A TUM file (`t x y z qx qy qz qw`) or an EuRoC ground-truth / state csv (`t_ns, p, q_wxyz, ...`)."""
    path = pathlib.Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such trajectory file")
    with open(path) as f:
        first = next((ln for ln in f if ln.strip() and not ln.startswith("#")), "")
    if "," in first:
        return read_euroc_groundtruth(path)
    return read_tum(path)


@dataclass
class AteResult:
    rmse: float
    mean: float
    median: float
    max: float
    n: int
    alignment: str
    scale: float
    t_s: np.ndarray = field(repr=False)          # seconds after the reference's first stamp
    errors: np.ndarray = field(repr=False)       # (n,) position error [m]
    est_aligned: np.ndarray = field(repr=False)  # (n, 3) aligned estimate positions
    ref: np.ndarray = field(repr=False)          # (n, 3) associated reference positions

    def summary(self) -> str:
        return (f"ATE ({self.alignment}, {self.n} poses): rmse {self.rmse * 100:.2f} cm, mean {self.mean * 100:.2f} cm,"
                f" median {self.median * 100:.2f} cm, max {self.max * 100:.2f} cm"
                + (f", scale {self.scale:.4f}" if self.alignment == "sim3" else ""))


@dataclass
class RpeResult:
    length: float   # segment length d [m]: reference path length between the two poses of a pair
    n: int          # number of pose pairs d apart
    mean: float     # mean relative translation error over the pairs [m]
    median: float
    rmse: float

    @property
    def percent(self) -> float:
        return 100.0 * self.mean / self.length


def _evo(traj: Trajectory, t0_ns: int):
    from evo.core.trajectory import PoseTrajectory3D

    return PoseTrajectory3D(positions_xyz=np.array(traj.p, dtype=float),
                            orientations_quat_wxyz=np.array(traj.q, dtype=float),
                            timestamps=(traj.t_ns - t0_ns) * 1e-9)


def _associate(est: Trajectory, ref: Trajectory, max_diff: float):
    from evo.core import sync

    t0 = int(ref.t_ns[0])
    try:
        r, e = sync.associate_trajectories(_evo(ref, t0), _evo(est, t0), max_diff=max_diff)
    except sync.SyncException:
        r = None
    if r is None or r.num_poses < 3:
        raise ValueError(f"only {0 if r is None else r.num_poses} poses of the estimate match the reference within {max_diff} s:"
                         " check that both use the same clock and units")
    return r, e


def _posyaw_align(src: np.ndarray, dst: np.ndarray):
    """Yaw rotation and translation minimizing |dst - (R_z(yaw) src + t)|^2 (closed form)."""
    ms, md = src.mean(0), dst.mean(0)
    a, b = src - ms, dst - md
    s = np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    c = np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])
    yaw = np.arctan2(s, c)
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    return R, md - R @ ms


def _fit(src: np.ndarray, dst: np.ndarray, align: str):
    """(R, t, s) with dst ~ s R src + t for the alignment mode."""
    if align in ("se3", "sim3"):
        from evo.core import geometry

        try:
            return geometry.umeyama_alignment(src.T, dst.T, with_scale=(align == "sim3"))
        except geometry.GeometryException as e:  # e.g. a trajectory that never moves
            raise ValueError(f"cannot {align}-align the trajectories ({e}); use --align none or posyaw") from e
    if align == "posyaw":
        return (*_posyaw_align(src, dst), 1.0)
    return np.eye(3), np.zeros(3), 1.0


def ate(est: Trajectory, ref: Trajectory, align: str = "se3", window: tuple[float, float] | None = None,
        max_diff: float = 0.01) -> AteResult:
    """Absolute trajectory error of `est` against `ref` (see module docstring). `window` is
    (start, end) in seconds after the reference's first stamp."""
    if align not in ALIGNMENTS:
        raise ValueError(f"alignment must be one of {ALIGNMENTS}, got '{align}'")
    r, e = _associate(est, ref, max_diff)
    t = np.asarray(r.timestamps)
    keep = np.ones(len(t), bool) if window is None else (t >= window[0]) & (t <= window[1])
    if keep.sum() < 3:
        raise ValueError(f"fewer than 3 associated poses in the window {window} s")
    P_ref, P_est = r.positions_xyz[keep], e.positions_xyz[keep]
    R, tr, scale = _fit(P_est, P_ref, align)
    aligned = scale * P_est @ R.T + tr
    err = np.linalg.norm(aligned - P_ref, axis=1)
    return AteResult(float(np.sqrt(np.mean(err**2))), float(err.mean()), float(np.median(err)), float(err.max()),
                     int(keep.sum()), align, float(scale), t[keep], err, aligned, P_ref)


def metrics_dict(a: AteResult, segments: list[RpeResult], window: tuple[float, float] | None = None,
                 align: str | None = None) -> dict:
    """The numbers of an ATE and its RPE segments as JSON-ready values (`previo eval --json`, batch results)."""
    return {"ate": {"rmse": a.rmse, "mean": a.mean, "median": a.median, "max": a.max, "n": a.n,
                    "alignment": a.alignment, "scale": a.scale, "window": window},
            "rpe": {"window": window, "align": align or a.alignment,
                    "segments": [{**vars(s), "percent": s.percent} for s in segments]}}


def path_length(traj: Trajectory) -> float:
    return float(np.linalg.norm(np.diff(traj.p, axis=0), axis=1).sum())


def fig7_segment_lengths(total_length: float) -> list[float]:
    """Forster Fig. 7's segments {10, 40, 90, 160, 250, 360} m = 10 k^2 m, scaled so that the longest is
    half the path (so that each length fits the sequence several times)."""
    return [0.5 * total_length * k * k / 36.0 for k in range(1, 7)]


def rpe(est: Trajectory, ref: Trajectory, lengths: list[float] | None = None, max_diff: float = 0.01,
        window: tuple[float, float] | None = None, align: str = "se3") -> list[RpeResult]:
    """Relative translation error over segments of the given path lengths (m), evo's RPE with
    delta_unit = meters: every pair of associated poses whose reference path length between them is
    d +- 10 %, the error the norm of the translation of (ref_i^-1 ref_j)^-1 (est_i^-1 est_j). `window`
    (seconds after the reference's first stamp) keeps the poses inside it, as for ate(). Relative poses
    do not change under a rigid motion of the whole estimate, so the se3, posyaw and none alignments
    give the same numbers; sim3 applies the scale fitted on the (windowed) positions first."""
    from evo.core import metrics

    if align not in ALIGNMENTS:
        raise ValueError(f"alignment must be one of {ALIGNMENTS}, got '{align}'")
    r, e = _associate(est, ref, max_diff)
    if window is not None:
        t = np.asarray(r.timestamps)
        ids = np.flatnonzero((t >= window[0]) & (t <= window[1]))
        if ids.size < 3:
            raise ValueError(f"fewer than 3 associated poses in the window {window} s")
        r.reduce_to_ids(ids)
        e.reduce_to_ids(ids)
    if align == "sim3":
        e.scale(_fit(e.positions_xyz, r.positions_xyz, "sim3")[2])
    if lengths is None:
        lengths = fig7_segment_lengths(float(r.path_length))
    out = []
    for d in lengths:
        m = metrics.RPE(metrics.PoseRelation.translation_part, delta=d, delta_unit=metrics.Unit.meters,
                        rel_delta_tol=0.1, all_pairs=True, pairs_from_reference=True)
        try:
            m.process_data((r, e))
        except metrics.MetricsException:
            continue  # segment longer than the sequence
        err = np.asarray(m.error)
        out.append(RpeResult(float(d), int(err.size), float(err.mean()), float(np.median(err)),
                             float(np.sqrt(np.mean(err**2)))))
    return out


def align_trajectory(est: Trajectory, ref: Trajectory, align: str = "se3", max_diff: float = 0.01) -> Trajectory:
    """The whole estimate moved by the alignment fitted on its poses associated with `ref` (for plots)."""
    r, e = _associate(est, ref, max_diff)
    R, tr, s = _fit(e.positions_xyz, r.positions_xyz, align)
    return Trajectory(est.t_ns, s * est.p @ R.T + tr, rot_to_quat(R[None] @ quat_to_rot(est.q)), est.v, est.b_g,
                       est.b_a)
