"""Numerical observability check of Martinelli's Theorems 1-2 on a simulated window: the rank and null
space of the batch information matrix J^T J of all bearings with respect to the initial state.

Parameters theta (right perturbations, docs/conventions.md): [dr_0 (3), dv_0 (3), dphi_0 (3), b_a (3), b_g (3), g (1),
f^1..f^Nf (3 each)] and, with `calibration=True`, [dt_BC (3), dphi_BC (3)]. The IMU samples are taken as exact
inputs (noise-free propagation from theta, zero-order hold), so J holds the information of the camera
through the IMU-driven motion. J is by central differences. Theory: the null space is spanned by the global
translation (r_0 and every f^i together, 3) and the yaw about gravity (1); everything else, biases, |g| and
the camera-IMU transform included, is observable under general motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from previo.geometry.rotations import so3_exp


@dataclass
class ObservabilityReport:
    """names (n,) of the parameters; singular_values of J (descending); rank; null_space (n, n - rank);
    expected (n, 4): the translation and yaw directions; principal_angles_deg between the two subspaces;
    unobservable_part[k]: |projection of parameter k's unit vector on the null space| (0 = observable);
    information: J^T J (n, n) with J whitened by the bearing sigma (its pseudo-inverse is the Cramer-Rao
    bound of any gauge-invariant function of theta)."""

    names: list
    singular_values: np.ndarray
    rank: int
    null_space: np.ndarray
    expected: np.ndarray
    principal_angles_deg: np.ndarray
    unobservable_part: np.ndarray
    information: np.ndarray


def _names(nf: int, calibration: bool) -> list:
    n = [f"r0_{a}" for a in "xyz"] + [f"v0_{a}" for a in "xyz"] + [f"phi0_{a}" for a in "xyz"]
    n += [f"ba_{a}" for a in "xyz"] + [f"bg_{a}" for a in "xyz"] + ["g"]
    n += [f"f{i + 1}_{a}" for i in range(nf) for a in "xyz"]
    if calibration:
        n += [f"tBC_{a}" for a in "xyz"] + [f"phiBC_{a}" for a in "xyz"]
    return n


def _predict(theta: np.ndarray, base: dict, acc, gyro, dt, frame_steps, nf: int, calibration: bool) -> np.ndarray:
    """Unit bearings (P, frames, N_f, 3) for a batch of parameter vectors theta (P, n), around `base`."""
    P = theta.shape[0]
    r = base["r"] + theta[:, 0:3]
    v = base["v"] + theta[:, 3:6]
    R = base["R"] @ so3_exp(theta[:, 6:9])
    ba = base["ba"] + theta[:, 9:12]
    bg = base["bg"] + theta[:, 12:15]
    g = np.stack([np.zeros(P), np.zeros(P), -(base["g"] + theta[:, 15])], -1)
    f = base["f"] + theta[:, 16:16 + 3 * nf].reshape(P, nf, 3)
    if calibration:
        k = 16 + 3 * nf
        t_BC = base["t_BC"] + theta[:, k:k + 3]
        R_BC = base["R_BC"] @ so3_exp(theta[:, k + 3:k + 6])
    else:
        t_BC = np.broadcast_to(base["t_BC"], (P, 3))
        R_BC = np.broadcast_to(base["R_BC"], (P, 3, 3))
    out = []
    want = set(frame_steps)
    for k in range(max(frame_steps) + 1):
        if k in want:
            pB = np.einsum("pji,pfj->pfi", R, f - r[:, None, :])
            pC = np.einsum("pji,pfj->pfi", R_BC, pB - t_BC[:, None, :])
            out.append(pC / np.linalg.norm(pC, axis=2, keepdims=True))
        if k < len(dt):
            a_w = np.einsum("pij,pj->pi", R, acc[k] - ba) + g
            r = r + v * dt[k] + 0.5 * a_w * dt[k] ** 2
            v = v + a_w * dt[k]
            R = R @ so3_exp((gyro[k] - bg) * dt[k])
    return np.stack(out, 1)


def observability(run, duration: float = 2.0, calibration: bool = False, h: float = 1e-6,
                  rel_tol: float = 1e-7) -> ObservabilityReport:
    """run: a previo.sim.martinelli_vi.MartinelliRun (its true state, biases, features and T_BC are the
    linearization point; its IMU samples the inputs) over [0, duration]."""
    t = (run.imu.t_ns - run.imu.t_ns[0]) * 1e-9
    n_steps = int(np.searchsorted(t, duration + 1e-9))
    dt = np.diff(t[:n_steps + 1])
    acc, gyro = run.imu.acc[:n_steps], run.imu.gyro[:n_steps]
    frame_steps = [int(np.searchsorted(run.imu.t_ns, ft)) for ft in run.frame_t_ns if ft - run.imu.t_ns[0] <= duration * 1e9 + 1]
    nf = run.features.shape[0]
    base = {"r": run.p[0], "v": run.v[0], "R": run.R[0], "ba": run.bias_acc[0], "bg": run.bias_gyro[0], "g": run.params.gravity,
                "f": run.features, "t_BC": run.T_BC[:3, 3], "R_BC": run.T_BC[:3, :3]}
    names = _names(nf, calibration)
    n = len(names)
    z0 = _predict(np.zeros((1, n)), base, acc, gyro, dt, frame_steps, nf, calibration)[0]
    # tangent bases at the nominal bearings: residual = B^T u
    ref = z0.reshape(-1, 3)
    a = np.where(np.abs(ref[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    e1 = np.cross(ref, a)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    B = np.stack([e1, np.cross(ref, e1)], -1)  # (M, 3, 2)
    pert = np.vstack([h * np.eye(n), -h * np.eye(n)])
    u = _predict(pert, base, acc, gyro, dt, frame_steps, nf, calibration).reshape(2 * n, -1, 3)
    res = np.einsum("mji,pmj->pmi", B, u).reshape(2 * n, -1)
    J = ((res[:n] - res[n:]) / (2 * h)).T / run.bearing_sigma
    sv = np.linalg.svd(J, compute_uv=False)
    Vt = np.linalg.svd(J)[2]
    rank = int(np.sum(sv > rel_tol * sv[0]))
    N = Vt[rank:].T
    # expected null directions: translation of r_0 and all features; yaw about world z
    E = np.zeros((n, 4))
    for k in range(3):
        E[k, k] = 1.0
        for i in range(nf):
            E[16 + 3 * i + k, k] = 1.0
    z = np.array([0.0, 0.0, 1.0])
    E[0:3, 3] = np.cross(z, base["r"])
    E[3:6, 3] = np.cross(z, base["v"])
    E[6:9, 3] = base["R"].T @ z
    for i in range(nf):
        E[16 + 3 * i:19 + 3 * i, 3] = np.cross(z, base["f"][i])
    Q, _ = np.linalg.qr(E)
    if N.shape[1]:
        cosines = np.clip(np.linalg.svd(Q.T @ N, compute_uv=False), -1, 1)
        angles = np.degrees(np.arccos(cosines))
        unobs = np.linalg.norm(N, axis=1)
    else:
        angles, unobs = np.zeros(0), np.zeros(n)
    return ObservabilityReport(names, sv, rank, N, E, angles, unobs, J.T @ J)


def scale_bound(run, duration: float, known_biases: bool = True) -> float:
    """Cramer-Rao bound on the relative standard deviation of the scale (the distance from the vehicle to
    the first feature at t = 0) from the bearings over [0, duration], with the IMU exact and, if
    known_biases, b_a, b_g and |g| known. Any unbiased estimator from this window has at least this spread."""
    r = observability(run, duration)
    d = run.features[0] - run.p[0]
    dist = np.linalg.norm(d)
    grad = np.zeros(len(r.names))
    grad[0:3] = -d / dist
    k = r.names.index("f1_x")
    grad[k:k + 3] = d / dist
    keep = np.array([i for i, nm in enumerate(r.names)
                     if not (known_biases and (nm.startswith(("ba_", "bg_")) or nm == "g"))])
    C = np.linalg.pinv(r.information[np.ix_(keep, keep)], rcond=1e-12, hermitian=True)
    return float(np.sqrt(grad[keep] @ C @ grad[keep]) / dist)
