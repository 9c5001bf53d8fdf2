"""The measurements of Martinelli's closed form as a `previo._core.InitWindow`: from IMU samples and
bearing frames (through previo.PreintegratedImu: C_{T_in}^{t_j} = Delta R_1j, S_j of eq. 9 = Delta p_1j), or
noise-free straight from a trajectory (eq. 9 evaluated on the true motion, for the resolvability studies).
"""

from __future__ import annotations

import numpy as np

from previo import ImuParams
from previo._core import InitWindow
from previo.datasets.imu import ImuData

# Preintegration noise densities do not enter the closed form; only gravity does.
_NOISE_FREE = {"gyro_noise_density": 0.0, "accel_noise_density": 0.0, "gyro_random_walk": 0.0, "accel_random_walk": 0.0}


def camera_transform(calibration=None) -> tuple[np.ndarray, np.ndarray]:
    """(R_BC, t_BC) from a previo.datasets.Calibration, a 4x4 T_BC, an (R_BC, t_BC) pair or None (identity)."""
    if calibration is None:
        return np.eye(3), np.zeros(3)
    if hasattr(calibration, "T_BC"):
        calibration = calibration.T_BC
    if isinstance(calibration, tuple) and len(calibration) == 2:
        R, t = (np.asarray(x, dtype=float) for x in calibration)
    else:
        T = np.asarray(calibration, dtype=float)
        if T.shape != (4, 4):
            raise ValueError(f"calibration: expected a Calibration, a 4x4 T_BC or (R_BC, t_BC), got shape {T.shape}")
        R, t = T[:3, :3], T[:3, 3]
    if R.shape != (3, 3) or t.shape != (3,):
        raise ValueError("calibration: R_BC must be 3x3 and t_BC a 3-vector")
    return np.ascontiguousarray(R), np.ascontiguousarray(t)


def window_from_measurements(imu: ImuData, frame_t_ns, bearings, gravity: float = 9.81, bias_acc=None,
                             bias_gyro=None) -> InitWindow:
    """imu: ImuData (zero-order hold); frame_t_ns (n_i,) int64 camera stamps inside the IMU stream;
    bearings (n_i, N_f, 3) camera-frame directions of the same N_f features in every frame; biases: the
    preintegration's linearization point (default zero). Times are taken relative to the first frame in
    int64 nanoseconds before the conversion to seconds."""
    frame_t_ns = np.asarray(frame_t_ns, dtype=np.int64)
    b = np.asarray(bearings, dtype=float)
    if frame_t_ns.ndim != 1 or b.ndim != 3 or b.shape[0] != frame_t_ns.shape[0] or b.shape[2] != 3:
        raise ValueError(f"bearings must have shape (n_i, N_f, 3) with n_i = len(frame_t_ns) = {frame_t_ns.shape[0]}, "
                         f"got {b.shape}")
    t0 = frame_t_ns[0]
    # only the samples that hold over the frames' span (and one more each side): the same window in time
    # bounded by the window, not by the stream (an hour of IMU was copied on every call)
    i0 = max(int(np.searchsorted(imu.t_ns, t0, side="right")) - 2, 0)
    i1 = int(np.searchsorted(imu.t_ns, frame_t_ns[-1], side="left")) + 2
    t, acc, gyro = imu.t_ns[i0:i1], imu.acc[i0:i1], imu.gyro[i0:i1]
    params = ImuParams(**_NOISE_FREE, gravity=gravity)
    return InitWindow.preintegrate(
        params, (t - t0) * 1e-9, np.ascontiguousarray(acc), np.ascontiguousarray(gyro),
        (frame_t_ns - t0) * 1e-9, np.ascontiguousarray(b.reshape(-1, 3)),
        np.zeros(3) if bias_acc is None else np.asarray(bias_acc, float),
        np.zeros(3) if bias_gyro is None else np.asarray(bias_gyro, float))


def window_from_trajectory(trajectory, frame_t, landmarks, calibration=None, gravity: float = 9.81) -> InitWindow:
    """Noise-free window on a previo.sim trajectory: frame times frame_t [s] (trajectory time), landmarks
    (N_f, 3) world points. Uses eq. (9) directly, S_j = R_1^T (p_j - p_1 - v_1 t_j - g t_j^2 / 2), so the
    window is exact for any motion (no IMU discretization)."""
    t = np.asarray(frame_t, dtype=float)
    s = trajectory.evaluate(t)
    R_BC, t_BC = camera_transform(calibration)
    L = np.atleast_2d(np.asarray(landmarks, dtype=float))
    g_w = np.array([0.0, 0.0, -gravity])
    dt = t - t[0]
    R1t = s.R[0].T
    R = np.einsum("ij,njk->nik", R1t, s.R)
    S = (s.p - s.p[0] - s.v[0] * dt[:, None] - 0.5 * g_w * (dt * dt)[:, None]) @ R1t.T
    p_B = np.einsum("nji,nfj->nfi", s.R, L[None, :, :] - s.p[:, None, :])  # R_j^T (f - p_j)
    p_C = (p_B - t_BC) @ R_BC                                               # R_BC^T (p_B - t_BC)
    bearings = p_C / np.linalg.norm(p_C, axis=2, keepdims=True)
    S[0] = 0.0
    R[0] = np.eye(3)
    return InitWindow.from_arrays(dt, np.ascontiguousarray(R), np.ascontiguousarray(S), np.ascontiguousarray(bearings))
