"""Camera rotation between two frames from the gyro, the front-end's rotation hint.

R_{C_0 C_1} = R_CB R_{B_0 B_1} R_BC with R_{B_0 B_1} = prod_k Exp((w_k - b_g) dt_k), the rotation part of
the preintegrated measurement (Forster eq. 26), samples held constant over [t_k, t_k+1) (zero-order hold).
"""

from __future__ import annotations

import numpy as np

from previo.geometry import so3_exp


def body_rotation(t_ns: np.ndarray, gyro: np.ndarray, t0_ns: int, t1_ns: int, bias_gyro=None) -> np.ndarray:
    """R_{B(t0) B(t1)} from gyro samples (N, 3) at times t_ns (N,), zero-order hold."""
    t = np.asarray(t_ns, dtype=np.int64)
    w = np.asarray(gyro, dtype=float).reshape(-1, 3)
    if len(t) != len(w):
        raise ValueError(f"gyro has {len(w)} rows but t_ns has {len(t)}")
    if t1_ns < t0_ns:
        raise ValueError(f"t1_ns={t1_ns} is before t0_ns={t0_ns}")
    if len(t) == 0 or t[0] > t0_ns:
        raise ValueError(f"no gyro sample at or before t0_ns={t0_ns}")
    bg = np.zeros(3) if bias_gyro is None else np.asarray(bias_gyro, dtype=float)
    # Samples k0..k1-1 (t[k] < t1) are held over [max(t_k, t0), min(t_k+1, t1)).
    k0 = int(np.searchsorted(t, t0_ns, side="right")) - 1
    k1 = max(int(np.searchsorted(t, t1_ns, side="left")), k0 + 1)
    inner = t[k0 + 1:k1]
    dt = (np.concatenate((inner, [t1_ns])) - np.concatenate(([t0_ns], inner))) * 1e-9
    R = np.eye(3)
    for phi in (w[k0:k1][dt > 0] - bg) * dt[dt > 0, None]:
        R = R @ so3_exp(phi)
    return R


def camera_rotation(R_BC: np.ndarray, R_B0B1: np.ndarray) -> np.ndarray:
    """R_{C_0 C_1} = R_BC^T R_{B_0 B_1} R_BC for the camera-to-body rotation R_BC (T_BC's rotation)."""
    R_BC = np.asarray(R_BC, dtype=float)
    return R_BC.T @ R_B0B1 @ R_BC
