"""Gravity alignment: the attitude R_WB from the gravity direction seen in the body frame, with the one
yaw convention of docs/conventions.md (Gravity alignment and yaw), and the yaw that aligns an attitude to
a reference (the gauge of a re-initialization)."""

from __future__ import annotations

import numpy as np

# Below this |cos| between body x and the vertical, body x fixes the yaw; above it (body x within 25.8 deg
# of the vertical, where its heading is ill-conditioned) body z does.
_X_HEADING_MAX_COS = 0.9


def gravity_aligned_rotation(G) -> np.ndarray:
    """R_WB with R_WB G = (0, 0, -|G|) for gravity G in body coordinates (at rest: G = -f, the specific
    force), and zero yaw: body x seen from above points along world +x, R_WB[1, 0] = 0 < R_WB[0, 0]
    (body z instead when body x is near the vertical)."""
    G = np.asarray(G, dtype=float).reshape(-1)
    n = float(np.linalg.norm(G)) if G.size == 3 else float("nan")
    if not (np.isfinite(n) and n > 0):
        raise ValueError(f"gravity_aligned_rotation: G must be a finite nonzero 3-vector, got {G.tolist()}")
    up = -G / n  # world z in body coordinates: the last row of R_WB
    ref = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < _X_HEADING_MAX_COS else np.array([0.0, 0.0, 1.0])
    x = ref - up * (up @ ref)  # world x in body coordinates: the heading axis made horizontal
    x /= np.linalg.norm(x)
    return np.vstack([x, np.cross(up, x), up])


def yaw_alignment(R_ref: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The rotation A about world z that best takes R to R_ref (A R ~ R_ref; 2-D Procrustes of R_ref R^T)."""
    M = np.asarray(R_ref, float) @ np.asarray(R, float).T
    a = np.arctan2(M[1, 0] - M[0, 1], M[0, 0] + M[1, 1])
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
