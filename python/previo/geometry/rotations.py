"""Batched rotation helpers in numpy: SO(3) Exp/Log (Forster eqs. 3-4) and Hamilton quaternions (w, x, y, z).

The vectorized counterparts of previo.geometry's per-rotation C++ maps, for whole streams;
tests/geometry/test_rotations.py checks them against those.
"""

from __future__ import annotations

import numpy as np


def hat(w: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 3, 3) skew-symmetric matrices, hat(w) @ x = w x x."""
    w = np.asarray(w, dtype=float)
    if w.shape == (3,):  # one vector: the filters' per-sample path, where np.stack's overhead dominates
        return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    z = np.zeros(w.shape[:-1])
    return np.stack(
        [
            np.stack([z, -w[..., 2], w[..., 1]], -1),
            np.stack([w[..., 2], z, -w[..., 0]], -1),
            np.stack([-w[..., 1], w[..., 0], z], -1),
        ],
        -2,
    )


def so3_exp(phi: np.ndarray) -> np.ndarray:
    """Rodrigues' formula (Forster eq. 3) for (..., 3) rotation vectors; Taylor terms near zero."""
    phi = np.asarray(phi, dtype=float)
    if phi.shape == (3,):  # one vector (as above)
        th2 = float(phi @ phi)
        th = np.sqrt(th2)
        a, b = (1.0 - th2 / 6.0, 0.5 - th2 / 24.0) if th2 < 1e-12 else (np.sin(th) / th, (1.0 - np.cos(th)) / th2)
        K = hat(phi)
        return np.eye(3) + a * K + b * (K @ K)
    th2 = np.sum(phi * phi, axis=-1)
    th = np.sqrt(th2)
    small = th2 < 1e-12
    ths = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th2 / 6.0, np.sin(ths) / ths)
    b = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(ths)) / (ths * ths))
    K = hat(phi)
    eye = np.broadcast_to(np.eye(3), K.shape)
    return eye + a[..., None, None] * K + b[..., None, None] * (K @ K)


def so3_log(R: np.ndarray) -> np.ndarray:
    """Log map (Forster eq. 4) of (..., 3, 3) rotations to rotation vectors, via quaternions (stable
    for all angles up to pi)."""
    q = rot_to_quat(R)
    w = q[..., 0]
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    # angle = 2 atan2(|v|, w), with w >= 0 from rot_to_quat so the angle is in [0, pi]
    ang = 2.0 * np.arctan2(s, w)
    small = s < 1e-12
    scale = np.where(small, 2.0 / np.where(w == 0, 1.0, w), ang / np.where(small, 1.0, s))
    return v * scale[..., None]


def quat_to_rot(q: np.ndarray) -> np.ndarray:
    """Hamilton quaternions (..., 4) as (w, x, y, z) -> rotation matrices (..., 3, 3). Normalizes first."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def rot_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) -> unit Hamilton quaternions (..., 4) (w, x, y, z) with w >= 0
    (Shepperd's method: the largest of the four diagonal combinations is the pivot)."""
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    cand = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    piv = np.argmax(cand, axis=-1)
    t = np.sqrt(np.maximum(np.take_along_axis(cand, piv[..., None], -1)[..., 0], 1e-300)) * 2.0  # 4 |q_piv|
    q = np.empty(R.shape[:-2] + (4,))
    d21, d02, d10 = R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]
    s01, s02, s12 = R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1]
    cases = [
        (t / 4, d21 / t, d02 / t, d10 / t),
        (d21 / t, t / 4, s01 / t, s02 / t),
        (d02 / t, s01 / t, t / 4, s12 / t),
        (d10 / t, s02 / t, s12 / t, t / 4),
    ]
    for i, c in enumerate(cases):
        m = piv == i
        for j in range(4):
            q[..., j] = np.where(m, c[j], q[..., j]) if i else c[j]
    q *= np.where(q[..., :1] < 0, -1.0, 1.0)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def slerp(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Spherical interpolation between unit quaternions (..., 4) at fractions s in [0, 1] (shortest arc),
    q0 Exp(s Log(q0^-1 q1)) in rotation-matrix form, returned as quaternions with w >= 0."""
    R0, R1 = quat_to_rot(q0), quat_to_rot(q1)
    d = so3_log(np.swapaxes(R0, -1, -2) @ R1)
    return rot_to_quat(R0 @ so3_exp(d * np.asarray(s, dtype=float)[..., None]))
