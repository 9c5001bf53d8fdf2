"""IMU noise model and on-manifold preintegration (Forster et al. section V), from the C++ core.

`PreintegratedImu` here is the compiled class with argument normalization: anything numpy can read as
a 3-vector (lists, int arrays, float32) is accepted, shapes are checked with a ValueError that names the
argument, and every result is a new numpy array.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from previo import _core

__all__ = ["ImuParams", "PreintegratedImu", "held_samples", "preintegrate_interval"]


class ImuParams(_core.ImuParams):
    """IMU noise model: continuous-time densities (Kalibr/EuRoC units, each in [0, 100]) and the gravity
    magnitude (0, 100]; world z up, g_W = (0, 0, -gravity)."""

    @staticmethod
    def from_yaml(path: Any) -> ImuParams:
        """A Kalibr imu.yaml (keys under `imu0:` or at the top) or a EuRoC imu0/sensor.yaml, through the one
        reader, previo.datasets.read_imu_yaml (`gravity` / `gravity_magnitude` read when present)."""
        from previo.datasets.calibration import read_imu_yaml

        return read_imu_yaml(path)[0]


def _dt(dt: Any) -> float:
    """dt as a float; a bool, a string or anything that is not a real number is a TypeError (True would be
    taken as 1 s, '0.005' parsed)."""
    if isinstance(dt, (bool, np.bool_)) or not isinstance(dt, (int, float, np.integer, np.floating)):
        raise TypeError(f"dt must be a number of seconds, got {type(dt).__name__}")
    return float(dt)


def _dt_array(dt: Any) -> npt.NDArray[np.float64]:
    a = np.asarray(dt)
    if a.dtype.kind not in "iuf":
        raise TypeError(f"dt must be numbers of seconds, got an array of {a.dtype}")
    return np.asarray(a, dtype=np.float64) if a.ndim == 0 else np.ascontiguousarray(a, dtype=np.float64)


def _vec3(x: Any, name: str) -> npt.NDArray[np.float64]:
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {a.shape}")
    return a


def _opt3(x: Any, name: str) -> npt.NDArray[np.float64] | None:
    return None if x is None else _vec3(x, name)


def _rows(x: Any, name: str) -> npt.NDArray[np.float64]:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {a.shape}")
    return a


class PreintegratedImu(_core.PreintegratedImu):
    """Preintegrated IMU measurements between two keyframes (Forster eqs. 25-36).

    Deltas are at the bias linearization point (bias_acc, bias_gyro); `covariance` is 9x9 in error
    order [rot, pos, vel]; `bias_jacobian` is 9x6, rows [rot, pos, vel], columns [b_a, b_g].
    """

    def __init__(self, params: ImuParams, bias_acc: Any = None, bias_gyro: Any = None) -> None:
        super().__init__(params, _opt3(bias_acc, "bias_acc"), _opt3(bias_gyro, "bias_gyro"))

    def integrate(self, acc: Any, gyro: Any, dt: float) -> None:
        """One sample (body-frame specific force, angular rate) held for dt seconds."""
        dt = _dt(dt)
        try:  # fast path: float64 numpy 3-vectors go straight to C++
            super().integrate(acc, gyro, dt)
        except TypeError:
            super().integrate(_vec3(acc, "acc"), _vec3(gyro, "gyro"), dt)

    def integrate_batch(self, acc: Any, gyro: Any, dt: Any) -> None:
        """N samples: acc, gyro (N, 3); dt a scalar or (N,). All rows are checked before any is
        integrated: a bad row raises ValueError naming it and leaves the object unchanged."""
        a, g = _rows(acc, "acc"), _rows(gyro, "gyro")
        d = _dt_array(dt)
        if d.ndim == 0:
            super().integrate_batch(a, g, _dt(dt) if not isinstance(dt, np.ndarray) else float(d))
        else:
            super().integrate_batch(a, g, d)

    def reset(self, bias_acc: Any = None, bias_gyro: Any = None) -> None:
        """Empties the deltas; a bias given here becomes the new linearization point (None keeps it)."""
        super().reset(_opt3(bias_acc, "bias_acc"), _opt3(bias_gyro, "bias_gyro"))

    def corrected(self, bias_acc: Any, bias_gyro: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(dR, dv, dp) at another bias by the first-order update of eq. (36)."""
        return super().corrected(_vec3(bias_acc, "bias_acc"), _vec3(bias_gyro, "bias_gyro"))

    def predict(self, R: Any, p: Any, v: Any, bias_acc: Any, bias_gyro: Any
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(R_j, p_j, v_j) from state i and a bias, with the bias-corrected deltas."""
        Rm = np.asarray(R, dtype=np.float64)
        if Rm.shape != (3, 3):
            raise ValueError(f"R must have shape (3, 3), got {Rm.shape}")
        return super().predict(Rm, _vec3(p, "p"), _vec3(v, "v"), _vec3(bias_acc, "bias_acc"),
                               _vec3(bias_gyro, "bias_gyro"))


def held_samples(t_ns: Any, acc: Any, gyro: Any, t0_ns: int, t1_ns: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(acc, gyro, dt) of the samples covering [t0_ns, t1_ns] under the zero-order hold of
    docs/conventions.md: sample k (at t_ns[k]) holds over [t_ns[k], t_ns[k+1]); the partial first and
    last intervals are clipped to the window. t_ns must be strictly increasing and cover the window."""
    t = np.asarray(t_ns, dtype=np.int64)
    if not t1_ns > t0_ns:
        raise ValueError(f"empty interval: t1_ns={t1_ns} <= t0_ns={t0_ns}")
    if t.size == 0 or t0_ns < t[0] or t1_ns > t[-1]:
        raise ValueError(f"IMU stream does not cover [{t0_ns}, {t1_ns}] ns"
                         + (f" (it spans [{t[0]}, {t[-1]}] ns)" if t.size else ""))
    first = int(np.searchsorted(t, t0_ns, side="right")) - 1  # sample holding at t0
    last = int(np.searchsorted(t, t1_ns, side="left"))        # first sample at or after t1
    edges = t[first:last + 1].copy()
    edges[0], edges[-1] = t0_ns, t1_ns
    return np.asarray(acc)[first:last], np.asarray(gyro)[first:last], np.diff(edges) * 1e-9


def preintegrate_interval(params: ImuParams, t_ns: Any, acc: Any, gyro: Any, t0_ns: int, t1_ns: int,
                          bias_acc: Any = None, bias_gyro: Any = None) -> PreintegratedImu:
    """Preintegrates the IMU stream over [t0_ns, t1_ns] (samples as in `held_samples`)."""
    a, g, dt = held_samples(t_ns, acc, gyro, t0_ns, t1_ns)
    pim = PreintegratedImu(params, bias_acc, bias_gyro)
    pim.integrate_batch(a, g, dt)
    return pim
