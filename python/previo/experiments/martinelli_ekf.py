"""Martinelli section VI.3 / Fig. 2: EKF final errors against the initial scale and attitude error, and
from the closed-form start.

The filter starts at T_in = 0 from the true state with every position-like quantity (r, v, p_x, p_z)
scaled by s (0.8 .. 1.3) and the attitude rotated by e deg on roll, pitch and yaw (0 .. 6), biases zero,
or from the closed form over the first 6 frames; it assumes the identity camera-IMU transform. P0 (not
given by the paper): sigma 0.1 m (r), 0.05 m/s (v), 1 deg (attitude), 0.1 m (p_x, p_z), 0.05 m/s^2 (b_a),
0.5 deg/s (b_g). "Diverged": final position error above --diverged metres, as a fraction of --trials
random trajectories (20 by default: a fraction in steps of 0.05; ~4 min on one core, --jobs splits the
trajectories over processes). Paper: divergence beyond 20% scale or 4 deg attitude error; convergence from
the closed form.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from previo.experiments.martinelli_common import closed_form_start
from previo.filter import EkfState, attitude_error_deg, run_ekf
from previo.geometry.rotations import so3_exp
from previo.sim.martinelli_vi import martinelli_vi_run

SCALES = (0.8, 0.9, 1.0, 1.1, 1.2, 1.3)
ATTITUDES = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


def initial_covariance() -> np.ndarray:
    s = np.r_[[0.1] * 3, [0.05] * 3, [np.radians(1.0)] * 3, [0.1] * 2, [0.05] * 3, [np.radians(0.5)] * 3]
    return np.diag(s**2)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--duration", type=float, default=10.0, help="run length [s] (default: %(default)s)")
    p.add_argument("--trials", type=int, default=20, help="random trajectories (default: %(default)s)")
    p.add_argument("--jobs", type=int, default=1, help="processes running trajectories in parallel (default: %(default)s)")
    p.add_argument("--diverged", type=float, default=0.5, help="final position error threshold [m] (default: %(default)s)")


def perturbed_start(run, scale: float, att_deg: float) -> EkfState:
    e = np.radians(att_deg)
    R_err = so3_exp(np.array([0, 0, e])) @ so3_exp(np.array([0, e, 0])) @ so3_exp(np.array([e, 0, 0]))
    f2 = run.features[1]
    return EkfState(scale * run.p[0], scale * run.v[0], R_err @ run.R[0], scale * f2[0], scale * f2[2], np.zeros(3),
                    np.zeros(3), np.zeros((0, 3)))


def final_errors(run, est) -> tuple[float, float, float]:
    """(position error [m], attitude error [deg], scale of p_x, p_z vs truth) at the last stamp."""
    k = len(est.t_ns) - 1
    pos = float(np.linalg.norm(est.r[k] - run.p[k]))
    att = float(attitude_error_deg(est.R[k], run.R[k]))
    f2 = run.features[1]
    sc = float(np.hypot(est.px[k], est.pz[k]) / np.hypot(f2[0], f2[2]))
    return pos, att, sc


def _setup(seed: int, duration: float):
    run_ = martinelli_vi_run(seed, duration)
    P0 = initial_covariance()
    kw: dict[str, Any] = {"params": run_.params, "bearing_sigma": run_.bearing_sigma}
    return run_, lambda x0, **more: run_ekf(run_.imu, run_.frame_t_ns, run_.bearings, x0, P0, **kw, **more)


def trial(job: tuple[int, float]) -> tuple[np.ndarray, np.ndarray]:
    """One random trajectory (seed, duration): final errors over SCALES x ATTITUDES (S, A, 3) and the
    closed-form start's (init scale, init attitude error, final errors) (5,)."""
    run_, ekf = _setup(*job)
    grid = np.array([[final_errors(run_, ekf(perturbed_start(run_, s, e))) for e in ATTITUDES] for s in SCALES])
    x0, s0, a0, _ = closed_form_start(run_)
    return grid, np.array([s0, a0, *final_errors(run_, ekf(x0))])


def figure_runs(seed: int, duration: float):
    """(run, EKF from the closed form, EKF at scale 1.1 and 1 deg, IMU only) of the trajectory drawn."""
    run_, ekf = _setup(seed, duration)
    return (run_, ekf(closed_form_start(run_)[0]), ekf(perturbed_start(run_, 1.1, 1.0)),
            ekf(perturbed_start(run_, 1.0, 0.0), use_camera=False))


def run(args) -> int:
    if args.trials < 1 or args.jobs < 1:
        raise ValueError("--trials and --jobs must be at least 1")
    start = time.perf_counter()
    jobs = [(args.seed * 1000 + tr, args.duration) for tr in range(args.trials)]
    bar = None
    if sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=args.trials, unit="trajectory", desc="martinelli-ekf", leave=False)

    def collect(results):
        out = []
        for res in results:
            out.append(res)
            if bar is not None:
                bar.update(1)
        return out

    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            results = collect(pool.map(trial, jobs))
    else:
        results = collect(map(trial, jobs))
    if bar is not None:
        bar.close()
    grid = np.array([r[0] for r in results])
    cf = np.array([r[1] for r in results])
    keep = figure_runs(*jobs[0])
    med = np.median(grid, axis=0)
    print(f"martinelli-ekf: {args.trials} trajectories of {args.duration:g} s (seed {args.seed}, "
          f"{time.perf_counter() - start:.0f} s); median final position error [m] (fraction of the trajectories "
          f"diverged, > {args.diverged} m)")
    print(f"{'scale / att [deg]':>18s}" + "".join(f"{e:>14.0f}" for e in ATTITUDES))
    for a, s in enumerate(SCALES):
        div = np.mean(grid[:, a, :, 0] > args.diverged, axis=0)
        print(f"{s:>18.1f}" + "".join(f"{med[a, b, 0]:7.3f} ({d:4.2f})" for b, d in enumerate(div)))
    print("\nmedian final attitude error [deg]")
    print(f"{'scale / att [deg]':>18s}" + "".join(f"{e:>8.0f}" for e in ATTITUDES))
    for a, s in enumerate(SCALES):
        print(f"{s:>18.1f}" + "".join(f"{med[a, b, 1]:8.2f}" for b in range(len(ATTITUDES))))
    print("\nclosed-form start (6 frames, identity calibration, zero biases):")
    print(f"{'trial':>6s} {'init scale':>11s} {'init att [deg]':>15s} {'final pos [m]':>14s} {'final att [deg]':>16s}")
    for tr in range(args.trials):
        print(f"{tr:6d} {cf[tr, 0]:11.3f} {cf[tr, 1]:15.3f} {cf[tr, 2]:14.3f} {cf[tr, 3]:16.3f}")
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_, est_cf, est_11, est_imu = keep
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.5))
    for lab, xy, st in (("true", run_.p, "b-"), ("EKF, scale 1.1, 1 deg", est_11.r, "r-"),
                        ("EKF from closed form", est_cf.r, "g-"), ("IMU only", est_imu.r, "k-")):
        ax[0].plot(xy[:, 0], xy[:, 1], st, label=lab, lw=1)
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("y [m]")
    ax[0].axis("equal")
    ax[0].legend(fontsize=8)
    ax[0].set_title("Fig. 2a-like: trajectories (trial 0)")
    im = ax[1].imshow(np.median(grid[..., 0], axis=0), origin="lower", aspect="auto", cmap="viridis")
    ax[1].set_xticks(range(len(ATTITUDES)), [f"{e:g}" for e in ATTITUDES])
    ax[1].set_yticks(range(len(SCALES)), [f"{s:g}" for s in SCALES])
    ax[1].set_xlabel("initial attitude error [deg] (roll = pitch = yaw)")
    ax[1].set_ylabel("initial scale factor")
    ax[1].set_title("median final position error [m]")
    fig.colorbar(im, ax=ax[1])
    fig.tight_layout()
    fig.savefig(out / "martinelli_ekf.png", dpi=120)
    print(f"wrote {out / 'martinelli_ekf.png'}")
    return 0
