"""Trajectories for the simulator: the true motion of the body (IMU) frame B in the world W.

Every trajectory answers `evaluate(t)` for an array of times t [s] (relative to its own start, t = 0 at
the first sample) with a `TrajectorySample` of exact values, not finite differences:

    R      (N, 3, 3)  R_WB
    p      (N, 3)     p_WB [m]
    v      (N, 3)     dp/dt, world frame [m/s]
    a      (N, 3)     dv/dt, world frame, gravity NOT included [m/s^2]
    omega  (N, 3)     body angular rate: dR/dt = R hat(omega) [rad/s]

Two kinds:

* `SmoothTrajectory`: analytic position and attitude (sums of polynomials and sinusoids; attitude from
  yaw-pitch-roll angles applied to a fixed base rotation). Used to design the scenarios.
* `PiecewiseTrajectory`: knots t_0 < ... < t_K with, on each [t_k, t_k+1), constant world acceleration a_k
  and constant body rate omega_k: R(t) = R_k Exp(omega_k (t - t_k)), v = v_k + a_k (t - t_k),
  p = p_k + v_k (t - t_k) + a_k (t - t_k)^2 / 2. On this motion the zero-order-hold IMU model of
  Forster eq. (24) is exact, so it is the ground truth the simulator writes and the IMU samples are
  derived from it (previo.sim.imu). Build one with `PiecewiseTrajectory.from_inputs` (integrate held
  accelerations and rates, as Martinelli's generator does) or `discretize(smooth, t)` (match a smooth
  trajectory's R and v at every knot; see docs/sim.md for the O(dt^2) position difference).

At a knot t_k, `evaluate` returns the values of the segment starting there (a_k, omega_k), as the IMU's
zero-order hold does. Times outside [t_start, t_end] extrapolate the first/last segment.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from previo.geometry.rotations import so3_exp, so3_log


@dataclass(frozen=True)
class TrajectorySample:
    """Exact kinematics at times t; see the module docstring for the meaning of each field."""

    t: np.ndarray
    R: np.ndarray
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    omega: np.ndarray


class ContinuousTrajectory(ABC):
    """Base class: a motion defined on [t_start, t_end] seconds (t_start = 0 for the scenarios)."""

    t_start: float = 0.0
    t_end: float

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    @abstractmethod
    def evaluate(self, t: np.ndarray) -> TrajectorySample:
        """Kinematics at the times t [s] (any shape (N,)); see the module docstring."""


# ----------------------------------------------------------------------------------------------------------
# Smooth trajectories


class Signal:
    """A vector function of time f(t) in R^d with exact first and second derivatives:
    f(t) = c0 + c1 t + c2 t^2 / 2 + sum_j A_j sin(w_j t + phi_j), times an optional smooth ramp r(t)
    that goes 0 -> 1 on [ramp_start, ramp_start + ramp_length] (quintic smoothstep, C2), applied to all
    terms but c0 with the time origin of the motion terms at ramp_start (f = c0 before the ramp)."""

    def __init__(self, c0, c1=None, c2=None, amp=None, freq=None, phase=None, ramp_start=None, ramp_length=1.0):
        self.c0 = np.asarray(c0, dtype=float)
        d = self.c0.shape[0]
        self.c1 = np.zeros(d) if c1 is None else np.asarray(c1, dtype=float)
        self.c2 = np.zeros(d) if c2 is None else np.asarray(c2, dtype=float)
        # sinusoids: (J, d) arrays
        self.amp = np.zeros((0, d)) if amp is None else np.atleast_2d(np.asarray(amp, dtype=float))
        self.freq = np.zeros((0, d)) if freq is None else np.atleast_2d(np.asarray(freq, dtype=float))
        self.phase = np.zeros_like(self.amp) if phase is None else np.atleast_2d(np.asarray(phase, dtype=float))
        self.ramp_start = ramp_start
        self.ramp_length = float(ramp_length)

    def _motion(self, t: np.ndarray):
        t = t[:, None]
        f = self.c1 * t + 0.5 * self.c2 * t * t
        df = self.c1 + self.c2 * t
        ddf = np.broadcast_to(self.c2, f.shape).copy()
        for A, w, ph in zip(self.amp, self.freq, self.phase):
            arg = w * t + ph
            f = f + A * np.sin(arg)
            df = df + A * w * np.cos(arg)
            ddf = ddf - A * w * w * np.sin(arg)
        return f, df, ddf

    def __call__(self, t: np.ndarray):
        """(f, df/dt, d2f/dt2), each (N, d)."""
        t = np.asarray(t, dtype=float)
        if self.ramp_start is None:
            f, df, ddf = self._motion(t)
            return self.c0 + f, df, ddf
        tau = t - self.ramp_start
        f, df, ddf = self._motion(tau)
        s = np.clip(tau / self.ramp_length, 0.0, 1.0)[:, None]
        L = self.ramp_length
        r = s**3 * (10 - 15 * s + 6 * s * s)
        dr = 30 * s * s * (1 - s) ** 2 / L
        ddr = 60 * s * (1 - s) * (1 - 2 * s) / (L * L)
        # before the ramp the motion terms are irrelevant (r = 0) and tau < 0 is harmless
        return self.c0 + r * f, dr * f + r * df, ddr * f + 2 * dr * df + r * ddf


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


class SmoothTrajectory(ContinuousTrajectory):
    """p(t) from a `Signal` in R^3; R_WB(t) = Rz(yaw) Ry(pitch) Rx(roll) R_base with (yaw, pitch, roll)
    from a `Signal` in R^3. omega is exact: for R_e = Rz Ry Rx the body rate is
    [roll' - sin(pitch) yaw', cos(roll) pitch' + sin(roll) cos(pitch) yaw', -sin(roll) pitch' + cos(roll)
    cos(pitch) yaw'], and R_base rotates it: omega = R_base^T omega_e."""

    def __init__(self, position: Signal, angles: Signal, duration: float, R_base=None):
        self.position = position
        self.angles = angles
        self.t_end = float(duration)
        self.R_base = np.eye(3) if R_base is None else np.asarray(R_base, dtype=float)

    def evaluate(self, t) -> TrajectorySample:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        p, v, a = self.position(t)
        ang, dang, _ = self.angles(t)
        y, pt, r = ang[:, 0], ang[:, 1], ang[:, 2]
        dy, dpt, dr = dang[:, 0], dang[:, 1], dang[:, 2]
        R = _rot_z(y) @ _rot_y(pt) @ _rot_x(r) @ self.R_base
        we = np.stack(
            [
                dr - np.sin(pt) * dy,
                np.cos(r) * dpt + np.sin(r) * np.cos(pt) * dy,
                -np.sin(r) * dpt + np.cos(r) * np.cos(pt) * dy,
            ],
            -1,
        )
        omega = we @ self.R_base  # R_base^T we, row-wise
        return TrajectorySample(t=t, R=R, p=p, v=v, a=a, omega=omega)


# ----------------------------------------------------------------------------------------------------------
# Piecewise constant-acceleration, constant-rate trajectories (exact for the zero-order-hold IMU model)


class PiecewiseTrajectory(ContinuousTrajectory):
    """Knots t (K+1,) [s], states at the knots R (K+1,3,3), p (K+1,3), v (K+1,3), and held inputs on
    [t_k, t_k+1): a (K,3) world acceleration (no gravity), omega (K,3) body rate. See the module docstring."""

    def __init__(self, t, R, p, v, a, omega):
        self.t = np.asarray(t, dtype=float)
        self.R = np.asarray(R, dtype=float)
        self.p = np.asarray(p, dtype=float)
        self.v = np.asarray(v, dtype=float)
        self.a = np.asarray(a, dtype=float)
        self.omega = np.asarray(omega, dtype=float)
        K = self.t.shape[0] - 1
        if K < 1 or self.a.shape != (K, 3) or self.omega.shape != (K, 3) or self.R.shape != (K + 1, 3, 3):
            raise ValueError("PiecewiseTrajectory: need K+1 >= 2 knots, R (K+1,3,3), p, v (K+1,3), a, omega (K,3)")
        if np.any(np.diff(self.t) <= 0):
            raise ValueError("PiecewiseTrajectory: knot times must be strictly increasing")
        self.t_start = float(self.t[0])
        self.t_end = float(self.t[-1])

    @classmethod
    def from_inputs(cls, t, R0, p0, v0, a, omega) -> PiecewiseTrajectory:
        """Integrates held world accelerations a (K,3) and body rates omega (K,3) from the initial state
        (R0, p0, v0) over the knots t (K+1,): exactly the recursion of Forster eq. (24) without noise."""
        t = np.asarray(t, dtype=float)
        a = np.asarray(a, dtype=float)
        omega = np.asarray(omega, dtype=float)
        dt = np.diff(t)
        dR = so3_exp(omega * dt[:, None])
        R = np.empty((t.shape[0], 3, 3))
        R[0] = R0
        for k in range(dt.shape[0]):
            R[k + 1] = R[k] @ dR[k]
        v = np.vstack([v0, np.asarray(v0, dtype=float) + np.cumsum(a * dt[:, None], axis=0)])
        dp = v[:-1] * dt[:, None] + 0.5 * a * (dt * dt)[:, None]
        p = np.vstack([p0, np.asarray(p0, dtype=float) + np.cumsum(dp, axis=0)])
        return cls(t, R, p, v, a, omega)

    def evaluate(self, t) -> TrajectorySample:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.a.shape[0] - 1)
        tau = (t - self.t[k])[:, None]
        a, w = self.a[k], self.omega[k]
        R = self.R[k] @ so3_exp(w * tau)
        v = self.v[k] + a * tau
        p = self.p[k] + self.v[k] * tau + 0.5 * a * tau * tau
        return TrajectorySample(t=t, R=R, p=p, v=v, a=a.copy(), omega=w.copy())


def discretize(traj: ContinuousTrajectory, t) -> PiecewiseTrajectory:
    """The piecewise trajectory on knots t that has exactly traj's R and v at every knot:
    omega_k = Log(R_k^T R_k+1) / dt_k, a_k = (v_k+1 - v_k) / dt_k, and p by the matching trapezoid
    p_k+1 = p_k + (v_k + v_k+1) dt_k / 2 from p(t_0). Its positions differ from traj's by O(dt^2) (the
    trapezoid error of integrating v; docs/sim.md), its rotations and velocities by rounding only."""
    t = np.asarray(t, dtype=float)
    s = traj.evaluate(t)
    dt = np.diff(t)
    omega = so3_log(np.swapaxes(s.R[:-1], -1, -2) @ s.R[1:]) / dt[:, None]
    a = np.diff(s.v, axis=0) / dt[:, None]
    p = np.vstack([s.p[0], s.p[0] + np.cumsum(0.5 * (s.v[:-1] + s.v[1:]) * dt[:, None], axis=0)])
    return PiecewiseTrajectory(t, s.R, p, s.v, a, omega)
