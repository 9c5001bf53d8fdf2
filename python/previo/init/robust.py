"""Outlier rejection and a bearing-angle check for the closed form (docs/martinelli.md, section 8).

The least squares of eq. (16) measures each residual in metres, proportional to the feature's depth, so
under pixel noise it can prefer a collapsed scene (depths -> 0, the vehicle's acceleration absorbed into a
tilted G). Here the closed-form (G, V) is refined on the quantity the camera measures, the bearing angle:
for fixed (G, V) the camera centres c_j = P_j + R_1j t_BC with P_j = V t_j + G t_j^2/2 + S_j (eq. 12) are
known, every feature is triangulated linearly, and (G on the sphere |G| = g, V) minimize the robust (Cauchy)
sum of squared angle errors in units of the bearing noise (variable projection over 5 unknowns, then 8
with the gyro bias). Features
whose angle errors exceed a chi-square gate are dropped and the refinement repeated on the inliers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from previo._core import InitWindow


@dataclass
class BearingFit:
    """G, V in the body frame at t_1; bias_gyro; features (N_f, 3) in that frame (triangulated); inliers (N_f,) bool;
    errors (n_i, N_f) bearing angle errors [rad]; rms_inliers [rad]; depths (n_i, N_f) along the observed
    bearing in frame j; success of the optimizer."""

    G: np.ndarray
    V: np.ndarray
    bias_gyro: np.ndarray
    features: np.ndarray
    inliers: np.ndarray
    errors: np.ndarray
    rms_inliers: float
    depths: np.ndarray
    success: bool


def _tangent_basis(b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (..., 3) orthogonal to the unit vectors b and to each other."""
    a = np.where(np.abs(b[..., :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    e1 = np.cross(b, a)
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    return e1, np.cross(b, e1)


class _Geometry:
    """Rotations, S_j, times and bearings of a window, with the camera-IMU transform; basis: the bearings'
    _tangent_basis when the caller has it already."""

    def __init__(self, window: InitWindow, bearings: np.ndarray, R_BC: np.ndarray, t_BC: np.ndarray,
                 basis: tuple[np.ndarray, np.ndarray] | None = None):
        n = window.n_frames
        self.t = np.asarray(window.t, float)
        self.S = np.asarray(window.S, float).reshape(n, 3)
        self.R = np.stack([np.asarray(window.rotation(j)) for j in range(n)])  # R_1j
        self.R_BC, self.t_BC = R_BC, t_BC
        self.b = np.asarray(bearings, float)                                  # (n, N_f, 3) camera frame
        self.M = self.R @ R_BC                                                # R_1j R_BC
        self.mu = self.b @ self.M.transpose(0, 2, 1)                          # R_1j R_BC b, frame 1
        self.e1, self.e2 = _tangent_basis(self.b) if basis is None else basis

    def subset(self, keep: np.ndarray) -> _Geometry:
        """The same window restricted to the features where keep is True."""
        out = object.__new__(_Geometry)
        out.__dict__.update(self.__dict__)
        out.b, out.mu, out.e1, out.e2 = self.b[:, keep], self.mu[:, keep], self.e1[:, keep], self.e2[:, keep]
        return out

    def centres(self, G, V) -> np.ndarray:
        """Camera centres c_j (n, 3) in the body frame at t_1."""
        t = self.t[:, None]
        return V * t + 0.5 * G * t * t + self.S + self.R @ self.t_BC

    def triangulate(self, c: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
        """Per feature, min sum_j w_j |(I - mu mu^T)(F - c_j)|^2 (weights 1/distance^2 give angles)."""
        P = np.eye(3) - self.mu[..., :, None] * self.mu[..., None, :]
        if w is not None:
            P = P * w[..., None, None]
        A = P.sum(0)
        rhs = (P @ c[:, None, :, None]).sum(0)[..., 0]
        return np.linalg.solve(A + 1e-12 * np.eye(3), rhs[..., None])[..., 0]

    def camera_points(self, F: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Features in camera j: R_BC^T (R_1j^T (F - P_j) - t_BC) = R_BC^T R_1j^T (F - c_j), (n, N_f, 3)."""
        return (F[None] - c[:, None]) @ self.M

    def structure(self, G, V) -> tuple[np.ndarray, np.ndarray]:
        """Features triangulated in angle units (one reweighting) and their camera-frame points."""
        c = self.centres(G, V)
        F = self.triangulate(c)
        d = F[None] - c[:, None]
        d2 = (d * d).sum(-1)
        F = self.triangulate(c, 1.0 / np.maximum(d2, 1e-6))
        return F, self.camera_points(F, c)

    def angle_residuals(self, p_C: np.ndarray) -> np.ndarray:
        """(n, N_f, 2) tangent-plane components of the predicted direction at the observed bearing (sin of
        the angle error for small errors; a point behind the camera gets residual 1 + its misalignment)."""
        u = p_C / np.maximum(np.linalg.norm(p_C, axis=-1, keepdims=True), 1e-300)
        r = np.stack([(self.e1 * u).sum(-1), (self.e2 * u).sum(-1)], -1)
        behind = (self.b * u).sum(-1) < 0
        return np.where(behind[..., None], np.sign(r) + r, r)


def translation_directions(window: InitWindow, bearings, R_BC, t_BC, rounds: int = 10) -> np.ndarray:
    """Unit direction d_j (n, 3) of c_j - c_1 (frame-1 body axes) for every frame j >= 2 (row 0 is zero),
    from two views with the gyro's rotations: (mu_1^i x mu_j^i) . d_j = 0 for every feature (epipolar
    coplanarity, linear in d_j), solved by the smallest singular vector and reweighted `rounds` times
    with Cauchy weights at 2.5 robust standard deviations (gross outliers). The sign is arbitrary."""
    geo = _Geometry(window, bearings, R_BC, t_BC)
    n = geo.b.shape[0]
    d = np.zeros((n, 3))
    for j in range(1, n):
        rows = np.cross(geo.mu[0], geo.mu[j])
        norm = np.linalg.norm(rows, axis=1)
        rows = rows / np.maximum(norm, np.median(norm))[:, None]  # a gross outlier's row is not longer
        w = np.ones(len(rows))
        for _ in range(rounds):
            d[j] = np.linalg.svd(rows * w[:, None], full_matrices=False)[2][-1]
            r = rows @ d[j]
            sigma = 1.4826 * np.median(np.abs(r)) + 1e-300
            w = 1.0 / np.sqrt(1.0 + (r / (2.5 * sigma)) ** 2)
    return d


def align_structure(window: InitWindow, bearings, R_BC, t_BC, gravity: float = 9.81
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """A start for refine_bearings that does not collapse: with the directions d_j of
    translation_directions, s_j d_j = V t_j + G t_j^2/2 + S_j + (R_1j - I) t_BC (the camera centre of
    eq. 12 relative to the first), linear in (G, V, s_2..s_n) and solved under |G| = g by the
    sphere-constrained least squares of section 2. A collapsed scene cannot fit here: the noise of each
    d_j is averaged over all features first, while c_j ~ 0 leaves the non-quadratic part of the motion.
    Returns (G, V, s) of the best local minimum, None when there is none."""
    from previo._core import sphere_constrained_lsq

    geo = _Geometry(window, bearings, R_BC, t_BC)
    d = translation_directions(window, bearings, R_BC, t_BC)
    n, t = len(geo.t), geo.t
    A = np.zeros((3 * (n - 1), 6 + n - 1))
    for j in range(1, n):
        rows = slice(3 * (j - 1), 3 * j)
        A[rows, :3] = 0.5 * t[j] ** 2 * np.eye(3)
        A[rows, 3:6] = t[j] * np.eye(3)
        A[rows, 5 + j] = -d[j]
    b = -(geo.S[1:] + (geo.R[1:] - np.eye(3)) @ t_BC).ravel()
    best = [x for x, _, _, local_min in sphere_constrained_lsq(A, b, gravity) if local_min]
    return (np.asarray(best[0][:3]), np.asarray(best[0][3:6]), np.asarray(best[0][6:])) if best else None


def _on_sphere(G0: np.ndarray, g: float):
    """Retraction G(d) = g normalize(G0 + T d) with T an orthonormal basis of the tangent plane at G0."""
    u = G0 / np.linalg.norm(G0)
    e1, e2 = _tangent_basis(u)
    T = g * np.column_stack([e1, e2])
    return lambda d: g * (u * g + T @ d) / np.linalg.norm(u * g + T @ d)


def refine_bearings(make_window, bearings, G0, V0, bias_gyro0, R_BC, t_BC, bearing_sigma: float,
                    gravity: float = 9.81, gate_probability: float = 0.999, rounds: int = 3,
                    gyro_bias_sigma: float = 0.05) -> BearingFit:
    """Robust bearing-angle refinement of (G, V, b_g) from (G0, V0, bias_gyro0) with chi-square outlier
    rejection; make_window(b_g) -> InitWindow preintegrated at the gyro bias b_g.

    Round 1: Cauchy-robust (scale 2 sigma) least squares over (G on |G| = g, V) at b_g = bias_gyro0 with
    the features triangulated inside (variable projection); later rounds: plain least squares on the
    inliers over (G, V, b_g) with a Gaussian prior of gyro_bias_sigma [rad/s] on b_g (the angles alone
    separate tilt, V and b_g weakly over a short window). After each round the features whose sum of
    squared angle errors over the n_i frames exceeds the chi^2(2 n_i) quantile gate_probability (in units of bearing_sigma^2) are
    dropped; stops when the inlier set no longer changes."""
    # Imported here: scipy.optimize and scipy.special take ~0.7 s to import, a quarter of a 30 s run's CPU
    # budget, and only in-motion starts get here. chdtri(k, 1 - p) is the chi^2(k) quantile p (what
    # scipy.stats.chi2.ppf computes, without importing scipy.stats: another 0.5 s).
    from scipy.optimize import least_squares
    from scipy.special import chdtri

    b = np.asarray(bearings, float)
    n, N = b.shape[:2]
    inl = np.ones(N, bool)
    G, V, bg = (np.asarray(x, float) for x in (G0, V0, bias_gyro0))
    gate = chdtri(2 * n, 1.0 - gate_probability)
    ok = False
    bg0 = bg.copy()
    e1, e2 = _tangent_basis(b)  # of the bearings only: one for every window and round
    for it in range(rounds):
        to_G = _on_sphere(G, gravity)
        free_bias = it > 0  # the first round, with the outliers still in, keeps b_g at its prior mean
        basis = (e1[:, inl], e2[:, inl])
        fixed = None if free_bias else _Geometry(make_window(bg0), b[:, inl], R_BC, t_BC, basis)

        def residuals(x, to_G=to_G, keep=inl, free_bias=free_bias, basis=basis, fixed=fixed):
            sub = fixed if fixed is not None else _Geometry(make_window(x[5:]), b[:, keep], R_BC, t_BC, basis)
            _, p_C = sub.structure(to_G(x[:2]), x[2:5])
            r = sub.angle_residuals(p_C).ravel() / bearing_sigma
            return np.r_[r, (x[5:] - bg0) / gyro_bias_sigma] if free_bias else r

        x0 = np.r_[0.0, 0.0, V, bg] if free_bias else np.r_[0.0, 0.0, V]
        sol = least_squares(residuals, x0, loss="linear" if free_bias else "cauchy", f_scale=2.0, x_scale="jac",
                            max_nfev=100)
        ok = bool(sol.success)
        G, V = to_G(sol.x[:2]), sol.x[2:5]
        bg = sol.x[5:] if free_bias else bg0
        geo = _Geometry(make_window(bg), b, R_BC, t_BC, (e1, e2))
        _, p_C = geo.structure(G, V)
        new = (np.linalg.norm(geo.angle_residuals(p_C), axis=-1) ** 2).sum(0) / bearing_sigma**2 <= gate
        if new.sum() < 3 or (free_bias and np.array_equal(new, inl)):
            break
        inl = new
    geo = _Geometry(make_window(bg), b, R_BC, t_BC, (e1, e2))
    F, p_C = geo.structure(G, V)
    err = np.linalg.norm(geo.angle_residuals(p_C), axis=-1)
    rms = float(np.sqrt(np.mean(err[:, inl] ** 2)))
    return BearingFit(G, V, bg, F, inl, err, rms, np.einsum("jfa,jfa->jf", p_C, geo.b), ok)


def robust_solution(make_window, bearings, starts, R_BC, t_BC, bearing_sigma: float, gravity: float = 9.81,
                    bias_gyro0=None, max_speed: float = 5.0, max_gyro_bias: float = 0.1,
                    min_inlier_fraction: float = 0.5, max_rms_sigmas: float = 2.0) -> tuple[BearingFit | None, str]:
    """refine_bearings from the alignment start (align_structure) and from every (G, V) in `starts` (the
    closed-form solutions); the fit that passes the sanity check with the most inliers, then the smallest
    inlier RMS. Sanity check of a fit: at least min_inlier_fraction of the features (and 5) inside the gate,
    every inlier at a positive depth along each of its bearings, inlier RMS bearing error <= max_rms_sigmas bearing_sigma,
    |V| <= max_speed [m/s], |b_g| <= max_gyro_bias [rad/s]. Returns (fit, '') or (None, why the best
    candidate failed)."""
    bg0 = np.zeros(3) if bias_gyro0 is None else np.asarray(bias_gyro0, float)
    N = np.asarray(bearings).shape[1]
    cands = list(starts)
    al = align_structure(make_window(bg0), bearings, R_BC, t_BC, gravity)
    if al is not None:
        cands.insert(0, al[:2])
    best, why = None, "no start for the bearing refinement"
    for G0, V0 in cands:
        fit = refine_bearings(make_window, bearings, G0, V0, bg0, R_BC, t_BC, bearing_sigma, gravity)
        k = int(fit.inliers.sum())
        fails = [m for bad, m in (
            (k < max(min(5, N), min_inlier_fraction * N), f"{k} of {N} features inside the gate"),
            (k and fit.depths[:, fit.inliers].min() <= 0, "an inlier behind a camera (negative depth along its bearing)"),
            (fit.rms_inliers > max_rms_sigmas * bearing_sigma,
             f"inlier bearing RMS {fit.rms_inliers / bearing_sigma:.2g} sigma > {max_rms_sigmas:g}"),
            (np.linalg.norm(fit.V) > max_speed, f"|V| = {np.linalg.norm(fit.V):.3g} m/s > {max_speed:g}"),
            (np.linalg.norm(fit.bias_gyro) > max_gyro_bias,
             f"|b_g| = {np.linalg.norm(fit.bias_gyro):.3g} rad/s > {max_gyro_bias:g}")) if bad]
        if fails:
            why = "bearing check failed: " + ", ".join(fails)
            continue
        if best is None or (k, -fit.rms_inliers) > (int(best.inliers.sum()), -best.rms_inliers):
            best = fit
    return (best, "") if best is not None else (None, why)
