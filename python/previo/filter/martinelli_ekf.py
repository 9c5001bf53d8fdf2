"""The EKF of Martinelli (IROS 2013) section VI: state x = [r, v, q, p_x, p_z, A_bias, Omega_bias, f^3..f^Nf]
in the paper's global frame (first feature at the origin, z up, second feature in the xz-plane at
(p_x, 0, p_z)). Propagation from the IMU (zero-order hold, measured = true + bias + noise as in
docs/conventions.md), bias random walks, and bearing updates of every feature in every camera frame.

Error state (17 + 3 (N_f - 2)): [dr, dv, dtheta, dp_x, dp_z, db_a, db_g, df^3, ...] with the attitude on the
right, R = R_hat Exp(dtheta) (docs/conventions.md). A bearing z (unit, camera frame) is compared with the predicted
h = p_C / |p_C| in the tangent plane of h: y = B^T z with B an orthonormal basis orthogonal to h, so the
residual is (to first order) the two angles between z and h, each with variance sigma^2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from previo.geometry.rotations import hat, so3_exp, so3_log

_RJ_SMALL = 1e-8


def _right_jacobian(phi):
    t = np.linalg.norm(phi)
    W = hat(phi)
    if t < _RJ_SMALL:
        return np.eye(3) - 0.5 * W
    return np.eye(3) - (1 - np.cos(t)) / t**2 * W + (t - np.sin(t)) / t**3 * (W @ W)


def _tangent_basis(u):
    a = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(u, a)
    e1 /= np.linalg.norm(e1)
    return np.column_stack([e1, np.cross(u, e1)])


@dataclass
class EkfState:
    """Nominal state: r, v (world), R = R_WB, p_x, p_z, b_a, b_g, extra features (N_f - 2, 3)."""

    r: np.ndarray
    v: np.ndarray
    R: np.ndarray
    px: float
    pz: float
    bias_acc: np.ndarray
    bias_gyro: np.ndarray
    features: np.ndarray

    def copy(self) -> EkfState:
        return EkfState(self.r.copy(), self.v.copy(), self.R.copy(), float(self.px), float(self.pz),
                        self.bias_acc.copy(), self.bias_gyro.copy(), self.features.copy())

    def landmarks(self) -> np.ndarray:
        """(N_f, 3): f^1 = 0, f^2 = (p_x, 0, p_z), then the extra features."""
        return np.vstack([np.zeros(3), [self.px, 0.0, self.pz], self.features.reshape(-1, 3)])

    @property
    def dim(self) -> int:
        return 17 + self.features.size


def global_frame_state(G, V, features, bias_acc=None, bias_gyro=None) -> EkfState:
    """The section VI state at T_in from the closed form's G, V and F^i (body frame at T_in, N_f >= 2):
    R_WB takes G to (0, 0, -g) and the yaw puts F^2 - F^1 in the xz-plane with p_x > 0; r = -R_WB F^1."""
    from previo.geometry.gravity import gravity_aligned_rotation

    F = np.asarray(features, float)
    if F.shape[0] < 2:
        raise ValueError("the global frame of section VI needs N_f >= 2 features")
    R_rp = gravity_aligned_rotation(G)
    d = R_rp @ (F[1] - F[0])
    if np.hypot(d[0], d[1]) < 1e-9:
        raise ValueError("features 1 and 2 lie on one vertical: the global frame of section VI is undefined")
    yaw = -np.arctan2(d[1], d[0])
    R = so3_exp(np.array([0.0, 0.0, yaw])) @ R_rp
    f = (F - F[0]) @ R.T
    return EkfState(r=-R @ F[0], v=R @ np.asarray(V, float), R=R, px=float(f[1, 0]), pz=float(f[1, 2]),
                    bias_acc=np.zeros(3) if bias_acc is None else np.asarray(bias_acc, float),
                    bias_gyro=np.zeros(3) if bias_gyro is None else np.asarray(bias_gyro, float),
                    features=f[2:].copy())


class MartinelliEkf:
    """EKF of section VI. params: previo.ImuParams (noise densities, random walks, gravity);
    bearing_sigma [rad]; T_BC: the camera pose in the body frame assumed by the filter (default identity,
    as in the paper's filter, while the simulated camera is slightly rotated and shifted)."""

    def __init__(self, x0: EkfState, P0: np.ndarray, params, bearing_sigma: float, T_BC=None):
        self.x = x0.copy()
        self.P = np.array(P0, dtype=float)
        if self.P.shape != (x0.dim, x0.dim):
            raise ValueError(f"P0 must be {x0.dim}x{x0.dim} for {2 + x0.features.shape[0]} features")
        self.params = params
        self.g = np.array([0.0, 0.0, -params.gravity])
        self.sigma = float(bearing_sigma)
        T = np.eye(4) if T_BC is None else np.asarray(T_BC, float)
        self.R_BC, self.t_BC = T[:3, :3], T[:3, 3]

    def transition(self, acc, gyro, dt: float):
        """(F, Q) of one held IMU sample at the current state: error-state transition and process noise."""
        return self._transition(acc, gyro, dt)[:2]

    def _transition(self, acc, gyro, dt: float):
        """(F, Q, Exp(w dt)): the rotation increment is shared with propagate()."""
        x, p = self.x, self.params
        a_b = np.asarray(acc, float) - x.bias_acc
        w = (np.asarray(gyro, float) - x.bias_gyro) * dt
        n = x.dim
        F = np.eye(n)
        Ra = x.R @ hat(a_b)
        dR = so3_exp(w)
        F[0:3, 3:6] = np.eye(3) * dt
        F[0:3, 6:9] = -0.5 * Ra * dt * dt
        F[0:3, 11:14] = -0.5 * x.R * dt * dt
        F[3:6, 6:9] = -Ra * dt
        F[3:6, 11:14] = -x.R * dt
        F[6:9, 6:9] = dR.T
        F[6:9, 14:17] = -_right_jacobian(w) * dt
        q = np.zeros(n)
        q[3:6] = p.accel_noise_density**2 * dt
        q[6:9] = p.gyro_noise_density**2 * dt
        q[11:14] = p.accel_random_walk**2 * dt
        q[14:17] = p.gyro_random_walk**2 * dt
        return F, np.diag(q), dR

    def propagate(self, acc, gyro, dt: float) -> None:
        F, Q, dR = self._transition(acc, gyro, dt)
        x = self.x
        a_w = x.R @ (np.asarray(acc, float) - x.bias_acc) + self.g
        x.r = x.r + x.v * dt + 0.5 * a_w * dt * dt
        x.v = x.v + a_w * dt
        x.R = x.R @ dR
        self.P = F @ self.P @ F.T + Q

    def measurement(self, bearings):
        """(y, H): tangent-plane residuals y = B^T z (2 N_f,), predicted 0, and H with y(x [+] d) ~= y - H d
        (B at the predicted bearing h(x), held fixed)."""
        x = self.x
        z = np.asarray(bearings, float)
        L = x.landmarks()
        if z.shape != L.shape:
            raise ValueError(f"expected bearings of shape {L.shape}, got {z.shape}")
        if not np.all(np.isfinite(z)):
            raise ValueError("non-finite bearing")
        m = L.shape[0]
        H = np.zeros((2 * m, x.dim))
        y = np.zeros(2 * m)
        for i in range(m):
            pB = x.R.T @ (L[i] - x.r)
            pC = self.R_BC.T @ (pB - self.t_BC)
            rng = np.linalg.norm(pC)
            B = _tangent_basis(pC / rng)
            y[2 * i:2 * i + 2] = B.T @ (z[i] / np.linalg.norm(z[i]))
            D = B.T @ self.R_BC.T / rng  # d(B^T h) / d p_B
            rows = slice(2 * i, 2 * i + 2)
            H[rows, 0:3] = -D @ x.R.T
            H[rows, 6:9] = D @ hat(pB)
            if i == 1:
                H[rows, 9] = D @ x.R.T[:, 0]
                H[rows, 10] = D @ x.R.T[:, 2]
            elif i >= 2:
                k = 17 + 3 * (i - 2)
                H[rows, k:k + 3] = D @ x.R.T
        return y, H

    def update(self, bearings) -> float:
        """Bearings (N_f, 3) of f^1, f^2, ... in the camera frame; returns the normalized innovation
        squared (NIS) of the update."""
        y, H = self.measurement(bearings)
        x, n = self.x, self.x.dim
        S = H @ self.P @ H.T + self.sigma**2 * np.eye(y.size)
        K = np.linalg.solve(S, H @ self.P).T
        dx = K @ y
        IKH = np.eye(n) - K @ H
        self.P = IKH @ self.P @ IKH.T + self.sigma**2 * K @ K.T  # Joseph form
        self.P = 0.5 * (self.P + self.P.T)
        x.r = x.r + dx[0:3]
        x.v = x.v + dx[3:6]
        x.R = x.R @ so3_exp(dx[6:9])
        x.px += dx[9]
        x.pz += dx[10]
        x.bias_acc = x.bias_acc + dx[11:14]
        x.bias_gyro = x.bias_gyro + dx[14:17]
        x.features = x.features + dx[17:].reshape(-1, 3)
        return float(y @ np.linalg.solve(S, y))


@dataclass
class EkfRun:
    """Estimates at every IMU stamp t_ns (N,): r, v (N, 3), R (N, 3, 3), px, pz (N,), bias_acc, bias_gyro
    (N, 3), sigma (N, dim) square roots of the covariance diagonal; nis (frames,)."""

    t_ns: np.ndarray
    r: np.ndarray
    v: np.ndarray
    R: np.ndarray
    px: np.ndarray
    pz: np.ndarray
    bias_acc: np.ndarray
    bias_gyro: np.ndarray
    sigma: np.ndarray
    nis: np.ndarray


def run_ekf(imu, frame_t_ns, bearings, x0: EkfState, P0, params, bearing_sigma: float, T_BC=None,
            use_camera: bool = True) -> EkfRun:
    """Runs the filter over the IMU stream (ImuData) from x0 at imu.t_ns[0]: at each stamp, the bearings
    of a frame with that stamp (frame_t_ns (F,), bearings (F, N_f, 3) ordered f^1, f^2, ...) update the
    state, then the sample propagates it to the next stamp. use_camera False: inertial dead reckoning."""
    ekf = MartinelliEkf(x0, P0, params, bearing_sigma, T_BC)
    t = np.asarray(imu.t_ns, dtype=np.int64)
    frame_t_ns = np.asarray(frame_t_ns, dtype=np.int64)
    fidx = {int(tf): j for j, tf in enumerate(frame_t_ns)}
    N = t.shape[0]
    out: dict[str, list] = {k: [] for k in ("r", "v", "R", "px", "pz", "ba", "bg", "sigma")}
    nis = []
    for k in range(N):
        j = fidx.get(int(t[k]))
        if use_camera and j is not None:
            nis.append(ekf.update(bearings[j]))
        x = ekf.x
        out["r"].append(x.r.copy())
        out["v"].append(x.v.copy())
        out["R"].append(x.R.copy())
        out["px"].append(x.px)
        out["pz"].append(x.pz)
        out["ba"].append(x.bias_acc.copy())
        out["bg"].append(x.bias_gyro.copy())
        out["sigma"].append(np.sqrt(np.maximum(np.diag(ekf.P), 0)))
        if k + 1 < N:
            ekf.propagate(imu.acc[k], imu.gyro[k], (t[k + 1] - t[k]) * 1e-9)
    return EkfRun(t, np.array(out["r"]), np.array(out["v"]), np.array(out["R"]), np.array(out["px"]),
                  np.array(out["pz"]), np.array(out["ba"]), np.array(out["bg"]), np.array(out["sigma"]),
                  np.array(nis))


def attitude_error_deg(R_est, R_true) -> np.ndarray:
    """Angle of R_true^T R_est [deg], for (..., 3, 3) stacks."""
    return np.degrees(np.linalg.norm(so3_log(np.swapaxes(R_true, -1, -2) @ R_est), axis=-1))
