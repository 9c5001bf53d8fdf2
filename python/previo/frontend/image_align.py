"""Sparse image alignment (SVO's direct frame-to-frame motion estimate; docs/frontend.md, Motion prior).

The relative pose T_cur_prev of the camera is refined, from an initial guess (the gyro rotation and no
translation), by minimizing the photometric error of 4 x 4 patches around the tracked points with a known
depth (the map points among the live tracks): each patch of the previous image, at its point's projection
in the current image, coarse to fine over the pyramid (from `levels` down to level 1, as SVO stops above
the base). Inverse compositional: the Jacobians are those of the previous image's patches, computed once
per level; the patch moves rigidly in the image with its centre (SVO's approximation).
"""

from __future__ import annotations

import numpy as np

from previo.frontend.patch_align import PyramidAtlas, bilinear, to_level

_P = 4
_O = np.arange(_P) - 0.5 * (_P - 1)
_OX, _OY = (g.ravel() for g in np.meshgrid(_O, _O))
_OB = np.arange(_P + 2) - 0.5 * (_P + 1)  # with a one-pixel border for the gradient
_OBX, _OBY = np.meshgrid(_OB, _OB)
MAX_POINTS = 60  # patches used (evenly sampled from the tracked map points)


def _exp(xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """SE(3) exponential of [rho, phi] (first-order translation part, enough for one Gauss-Newton step)."""
    phi = xi[3:]
    th = np.linalg.norm(phi)
    K = np.array([[0.0, -phi[2], phi[1]], [phi[2], 0.0, -phi[0]], [-phi[1], phi[0], 0.0]])
    if th < 1e-9:
        R = np.eye(3) + K
    else:
        R = np.eye(3) + np.sin(th) / th * K + (1 - np.cos(th)) / th**2 * K @ K
    return R, xi[:3]


def sparse_align(cam, prev: PyramidAtlas, cur: PyramidAtlas, px_prev: np.ndarray, P_prev: np.ndarray,
                 R_cp: np.ndarray, t_cp: np.ndarray, levels: int, iterations: int = 5
                 ) -> tuple[np.ndarray, np.ndarray, int]:
    """Refined (R_cp, t_cp) (a point P in the previous camera is R_cp P + t_cp in the current one) from the
    previous pixels px_prev (K, 2) of points P_prev (K, 3) in the previous camera frame; returns the pose
    and the number of Gauss-Newton iterations run. At the finest level the pose with the lowest
    photometric error among those evaluated (the guess included) is returned: a diverging alignment
    falls back rather than misleads. With fewer than 8 points the guess is returned."""
    R, t = np.asarray(R_cp, float).copy(), np.asarray(t_cp, float).copy()
    if len(px_prev) < 8:
        return R, t, 0
    pick = np.linspace(0, len(px_prev) - 1, min(len(px_prev), MAX_POINTS)).astype(int)
    px_prev, P_prev = px_prev[pick], P_prev[pick]
    K = len(px_prev)
    z = P_prev[:, 2]
    x, y = P_prev[:, 0] / z, P_prev[:, 1] / z
    # d pixel / d P in the previous camera: (d px / d xn) (d xn / d P).
    Jxn = cam.pixel_jacobian(np.c_[x, y])
    dxn = np.zeros((K, 2, 3))
    dxn[:, 0, 0] = dxn[:, 1, 1] = 1 / z
    dxn[:, 0, 2], dxn[:, 1, 2] = -x / z, -y / z
    Jp = Jxn @ dxn  # (K, 2, 3)
    # d P / d xi for a perturbation P -> P + rho + phi x P of the previous-frame points (inverse compositional).
    dP = np.zeros((K, 3, 6))
    dP[:, :, :3] = np.eye(3)
    X, Y, Z = P_prev.T
    zero = np.zeros(K)
    dP[:, :, 3:] = -np.stack((np.stack((zero, -Z, Y), 1), np.stack((Z, zero, -X), 1), np.stack((-Y, X, zero), 1)), 1)
    Jpix = Jp @ dP  # (K, 2, 6) d px / d xi at level 0
    n_it = 0
    for L in range(levels, 0, -1):
        s = 2.0 ** -L
        lv = np.full(K, L)
        c = to_level(px_prev, L) + np.c_[prev.x0[lv], np.zeros(K)]
        xs, ys = c[:, 0, None, None] + _OBX, c[:, 1, None, None] + _OBY
        h, w = prev.shape[L]
        x0 = prev.x0[L]
        B, inside = bilinear(prev.image[None], np.zeros(K, np.int64), xs, ys)
        inside &= (xs.min((1, 2)) >= x0) & (xs.max((1, 2)) <= x0 + w - 1) & (ys.min((1, 2)) >= 0) & \
            (ys.max((1, 2)) <= h - 1)
        ref = B[:, 1:-1, 1:-1].reshape(K, -1)
        gx = 0.5 * (B[:, 1:-1, 2:] - B[:, 1:-1, :-2]).reshape(K, -1)
        gy = 0.5 * (B[:, 2:, 1:-1] - B[:, :-2, 1:-1]).reshape(K, -1)
        J = (gx[:, :, None] * Jpix[:, None, 0, :] + gy[:, :, None] * Jpix[:, None, 1, :]) * s  # (K, 16, 6)
        J = J[inside].reshape(-1, 6)
        use = np.flatnonzero(inside)
        if len(use) < 8:
            continue
        H = J.T @ J + 1e-6 * np.eye(6)
        HJ = np.linalg.solve(H, J.T).T.reshape(len(use), _P * _P, 6)  # rows of H^-1 J^T, fixed (inverse compositional)

        def residual(R, t, L=L, use=use, ref=ref):
            """Photometric residuals (patches, 16) at pose (R, t), 0 for patches outside; None if a point
            falls behind the camera."""
            Pc = P_prev[use] @ R.T + t
            if not (Pc[:, 2] > 0.05).all():
                return None
            uv = to_level(cam.project(Pc), L)
            cx, cy = uv[:, 0, None] + _OX + cur.x0[L], uv[:, 1, None] + _OY
            hc, wc = cur.shape[L]
            I, ins = bilinear(cur.image[None], np.zeros(len(use), np.int64), cx, cy)
            ins &= (cx.min(1) >= cur.x0[L]) & (cx.max(1) <= cur.x0[L] + wc - 1) & (cy.max(1) <= hc - 1) & (cy.min(1) >= 0)
            return np.where(ins[:, None], I - ref[use], 0.0)

        # At the finest level the guess competes too: the pose returned is the best evaluated there.
        best = None
        if L == 1:
            r0 = residual(R_cp, t_cp)
            best = (np.inf if r0 is None else float(np.mean(r0 * r0)), np.asarray(R_cp, float), np.asarray(t_cp, float))
        for _ in range(iterations):
            n_it += 1
            r = residual(R, t)
            if r is None:
                break
            if best is not None and float(np.mean(r * r)) < best[0]:
                best = (float(np.mean(r * r)), R.copy(), t.copy())
            # I_cur(pi(T P)) = I_prev(pi(exp(xi) P)) to first order: xi = H^-1 J^T r, and since the
            # increment acts on the previous-frame points (inverse compositional), T <- T exp(xi)^-1.
            xi = np.einsum("kni,kn->i", HJ, r)
            dR, dt = _exp(xi)
            R_inv, t_inv = dR.T, -dR.T @ dt
            t = R @ t_inv + t
            R = R @ R_inv
            if np.linalg.norm(xi) < 3e-4:
                break
        if best is not None:
            R, t = best[1], best[2]
    return R, t, n_it
