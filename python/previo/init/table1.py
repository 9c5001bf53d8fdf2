"""The cases of Martinelli's Table I and Properties 1, 2, 4 and 6 on noise-free motions: each case builds a
window straight from eq. (9) on a previo.sim trajectory and reads the number of solutions off N(Xi)
(Theorem 3). Used by `previo reproduce martinelli-table1` and tests/init.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from previo.init.closed_form import resolvability
from previo.init.window import window_from_trajectory
from previo.sim.trajectory import Signal, SmoothTrajectory

FRAME_DT = 0.2  # [s] between camera frames
# Four features a few metres from the path, in general position.
LANDMARKS = np.array([[2.0, 0.3, 1.0], [-1.0, 2.5, 0.4], [1.5, -2.0, 2.2], [-2.0, -1.0, -1.5]])
ROTATION = Signal([0.1, -0.2, 0.3], amp=[[0.3, 0.2, 0.25]], freq=[[1.3, 0.9, 1.7]], phase=[[0.2, 1.0, 2.0]])
P1 = np.array([0.5, 0.5, 0.5])


def motion(kind: str, duration: float = 3.0) -> SmoothTrajectory:
    """'varying' (time-varying acceleration), 'constant-acceleration' or 'constant-speed'; all rotate."""
    if kind == "varying":
        pos = Signal(P1, c1=[0.3, -0.2, 0.1], c2=[0.5, 0.4, -0.3], amp=[[0.4, 0.3, 0.35]], freq=[[2.1, 1.7, 2.9]],
                     phase=[[0.3, 1.1, 2.3]])
    elif kind == "constant-acceleration":
        pos = Signal(P1, c1=[0.3, -0.2, 0.1], c2=[0.8, 0.5, -0.6])
    elif kind == "constant-speed":
        pos = Signal(P1, c1=[0.3, -0.2, 0.1])
    else:
        raise ValueError(f"unknown motion '{kind}' (varying, constant-acceleration, constant-speed)")
    return SmoothTrajectory(pos, ROTATION, duration)


def frame_times(n_frames: int) -> np.ndarray:
    return FRAME_DT * np.arange(n_frames)


def case(kind: str, n_frames: int, n_features: int, rel_tol: float = 1e-9):
    """Resolvability of the window of n_frames frames observing the first n_features LANDMARKS."""
    w = window_from_trajectory(motion(kind), frame_times(n_frames), LANDMARKS[:n_features])
    return resolvability(w, rel_tol=rel_tol)


@dataclass(frozen=True)
class Row:
    motion: str            # a motion of `motion`, or "any" for the rows that hold for every motion
    cases: tuple           # ((n_i, N_f), ...): representatives of the row's ranges
    paper: str             # Table I's entry: "unique", "two" or "infinite"
    label: str


# Table I, one representative set of (n_i, N_f) per row ("N_f >= 2" -> 2 and 3, "n_i >= 5" -> 5 and 6, ...).
TABLE1 = (
    Row("varying", ((4, 2), (4, 3), (5, 1), (5, 2), (6, 1), (6, 3)), "unique",
        "Varying acceleration, n_i = 4, N_f >= 2; n_i >= 5, any N_f"),
    Row("varying", ((3, 2), (3, 3), (4, 1)), "two", "Varying acceleration, n_i = 3, N_f >= 2; n_i = 4, N_f = 1"),
    Row("constant-acceleration", ((3, 2), (3, 3), (4, 1), (4, 2), (5, 1), (6, 3)), "two",
        "Constant, non-null acceleration, n_i = 3, N_f >= 2; n_i >= 4, any N_f"),
    Row("constant-speed", ((3, 2), (4, 1), (4, 2), (5, 1), (6, 3)), "infinite", "Constant speed, any n_i, N_f"),
    Row("any", ((2, 1), (2, 3), (3, 1)), "infinite", "Any motion, n_i <= 2, any N_f; n_i = 3, N_f = 1"),
)

MOTIONS = ("varying", "constant-acceleration", "constant-speed")


def table1_results():
    """[(row, motion, n_i, N_f, Resolvability)] for every case of TABLE1 ("any" expands to all MOTIONS)."""
    out = []
    for row in TABLE1:
        for kind in (MOTIONS if row.motion == "any" else (row.motion,)):
            for ni, nf in row.cases:
                out.append((row, kind, ni, nf, case(kind, ni, nf)))
    return out


# ------------------------------------------------------------------------------------------------------
# Degenerate layouts of Properties 2 and 4: trajectories bent so that a spanning condition fails.


def _through(target_t: float, target: np.ndarray) -> SmoothTrajectory:
    """The 'varying' motion with its initial velocity changed so that p(target_t) = target."""
    base = motion("varying")
    pos = base.position
    c1 = pos.c1 + (target - base.position(np.array([target_t]))[0][0]) / target_t
    return SmoothTrajectory(Signal(pos.c0, c1=c1, c2=pos.c2, amp=pos.amp, freq=pos.freq, phase=pos.phase), ROTATION,
                            base.duration)


def _in_plane(times, point: np.ndarray, normal: np.ndarray) -> SmoothTrajectory:
    """The 'varying' motion with the normal components of its velocity and acceleration terms changed so
    that p(t) lies in the plane through `point` with `normal` at both `times` (two linear conditions)."""
    base = motion("varying")
    pos = base.position
    n = normal / np.linalg.norm(normal)
    off = np.array([n @ (base.position(np.array([t]))[0][0] - point) for t in times])
    A = np.array([[t, 0.5 * t * t] for t in times])
    alpha, beta = np.linalg.solve(A, -off)
    sig = Signal(pos.c0, c1=pos.c1 + alpha * n, c2=pos.c2 + beta * n, amp=pos.amp, freq=pos.freq, phase=pos.phase)
    return SmoothTrajectory(sig, ROTATION, base.duration)


def property2_layout(violate: str | None, rel_tol: float = 1e-9):
    """n_i = 3, N_f = 2. violate None: general layout; 'span': p(t_2) and p(t_3) in the plane of p(t_1), f^1,
    f^2, so F_1^1, F_1^2 and chi_j span only a plane for both j (condition 1 fails whichever j plays its
    role); 'parallel': p(t_3) on the line through f^1 and f^2, so F_3^1 is proportional to F_3^2 and, for
    j = 3, condition 1 fails as well (condition 2 fails whichever j plays its role)."""
    f1, f2 = LANDMARKS[0], LANDMARKS[1]
    t = frame_times(3)
    p1 = motion("varying").evaluate(t[:1]).p[0]
    if violate is None:
        traj = motion("varying")
    elif violate == "span":
        traj = _in_plane(t[1:], p1, np.cross(f1 - p1, f2 - p1))
    elif violate == "parallel":
        traj = _through(t[2], f2 + 0.8 * (f2 - f1))
    else:
        raise ValueError("violate must be None, 'span' or 'parallel'")
    return resolvability(window_from_trajectory(traj, t, LANDMARKS[:2]), rel_tol=rel_tol)


def property4_layout(coplanar: bool, rel_tol: float = 1e-9):
    """n_i = 4, N_f = 1. coplanar: the motion and the feature lie in one plane (z = 0.5), so F_1, chi_2,
    chi_3, chi_4 do not span 3D."""
    t = frame_times(4)
    if not coplanar:
        return case("varying", 4, 1, rel_tol)
    base = motion("varying").position
    flat = np.array([1.0, 1.0, 0.0])
    sig = Signal(P1, c1=base.c1 * flat, c2=base.c2 * flat, amp=base.amp * flat, freq=base.freq, phase=base.phase)
    feature = np.array([[2.0, 0.3, P1[2]]])
    return resolvability(window_from_trajectory(SmoothTrajectory(sig, ROTATION, 3.0), t, feature), rel_tol=rel_tol)
