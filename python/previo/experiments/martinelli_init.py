"""Martinelli section VI.3: closed form over the first 6 camera frames, Monte Carlo scale and attitude error.

Each run simulates the martinelli-vi scenario (100 Hz IMU with noise and time-varying biases, bearings at
10 Hz with 1 deg noise, the slightly wrong camera-IMU calibration) and solves the closed form with the
identity calibration and zero biases. Paper: never more than 8% scale error and 0.7 deg attitude error.
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

from previo.experiments.martinelli_common import closed_form_start
from previo.init.observability import scale_bound
from previo.sim.martinelli_vi import martinelli_vi_run


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--runs", type=int, default=500, help="Monte Carlo runs (default: %(default)s)")
    p.add_argument("--frames", type=int, default=6, help="camera frames in the window (default: %(default)s)")


def monte_carlo(runs: int, frames: int, seed: int, imu_noise: bool = True, camera_noise: bool = True) -> np.ndarray:
    """(runs, 3): scale factor, attitude error [deg], number of admissible solutions. imu_noise False: exact
    samples but the biases stay; camera_noise False: exact bearings (the calibration error stays)."""
    out = np.empty((runs, 3))
    duration = 0.1 * (frames - 1) + 0.05
    for k in range(runs):
        run = martinelli_vi_run(seed * 100003 + k, duration, imu_noise, camera_noise)
        _, scale, att, n = closed_form_start(run, frames)
        out[k] = scale, att, n
    return out


def run(args) -> int:
    q = [50, 90, 95, 99, 100]
    print(f"martinelli-init: closed form over {args.frames} frames, {args.runs} runs (seed {args.seed}), identity "
          "calibration and zero biases in the solver")
    print(f"{'case':34s}{'quantity':22s}" + "".join(f"{'p' + str(p):>9s}" for p in q) + f"{'paper max':>11s}")
    cases = (("full section VI noise", True, True), ("exact bearings (IMU noise+bias)", True, False),
             ("exact IMU and bearings (bias+cal)", False, False))
    for label, imu_noise, camera_noise in cases:
        r = monte_carlo(args.runs, args.frames, args.seed, imu_noise, camera_noise)
        e, a = np.abs(r[:, 0] - 1) * 100, r[:, 1]
        if imu_noise and camera_noise:
            res, err, att = r, e, a
        print(f"{label:34s}{'scale error [%]':22s}" + "".join(f"{np.percentile(e, p):9.2f}" for p in q) + f"{'8':>11s}")
        print(f"{'':34s}{'attitude error [deg]':22s}" + "".join(f"{np.percentile(a, p):9.3f}" for p in q) + f"{'0.7':>11s}")
    crb = [scale_bound(martinelli_vi_run(args.seed * 100003 + k, 0.1 * args.frames, False, False),
                       0.1 * (args.frames - 1)) * 100 for k in range(min(args.runs, 50))]
    print(f"{'Cramer-Rao bound (IMU exact,':34s}{'scale std [%]':22s}" + "".join(f"{np.percentile(crb, p):9.1f}" for p in q))
    print(f"{' b_a, b_g, |g| known)':34s}(first {len(crb)} runs: no estimator from this window can do better)")
    print(f"full noise: runs within the paper's bounds: scale {np.mean(err <= 8) * 100:.1f}%, attitude "
          f"{np.mean(att <= 0.7) * 100:.1f}%; two admissible solutions in {np.mean(res[:, 2] > 1) * 100:.1f}% of the runs")
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    np.savetxt(out / "martinelli_init.csv", res, delimiter=",", header="scale,attitude_error_deg,admissible_solutions")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].hist(err, bins=40)
    ax[0].axvline(8, color="r", ls="--", label="paper bound 8%")
    ax[0].set_xlabel("scale error [%]")
    ax[0].legend()
    ax[1].hist(att, bins=40)
    ax[1].axvline(0.7, color="r", ls="--", label="paper bound 0.7 deg")
    ax[1].set_xlabel("attitude error [deg]")
    ax[1].legend()
    fig.suptitle(f"Closed form over {args.frames} frames, {args.runs} Monte Carlo runs")
    fig.tight_layout()
    fig.savefig(out / "martinelli_init.png", dpi=120)
    print(f"wrote {out / 'martinelli_init.png'} and {out / 'martinelli_init.csv'}")
    return 0
