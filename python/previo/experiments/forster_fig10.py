"""Forster et al. Fig. 10: error of the first-order bias update (eq. 36) against re-integration.

Protocol of section VIII (text beside Fig. 10): preintegrate 100 IMU samples at a bias estimate b;
perturb both biases by db of a given magnitude (0.04 to 0.2) in a random direction; re-integrate at
b + db and compare with the first-order correction; statistics over 1000 Monte Carlo runs per magnitude.
The motion of each run is random: rates ~N(0, 1 rad/s) per axis, specific force gravity + N(0, 1 m/s^2),
200 Hz. The paper does not state the units of |db|: we apply |db| in rad/s to the gyro bias and in m/s^2
to the accelerometer bias.
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

import previo
from previo.geometry import so3_log

MAGNITUDES = (0.04, 0.08, 0.12, 0.16, 0.2)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--runs", type=int, default=1000, help="Monte Carlo runs per magnitude (default: %(default)s)")
    p.add_argument("--samples", type=int, default=100, help="IMU samples per preintegration (default: %(default)s)")


def random_direction(rng: np.random.Generator) -> np.ndarray:
    d = rng.normal(size=3)
    return d / np.linalg.norm(d)


def simulate(runs: int, samples: int, seed: int) -> dict[float, np.ndarray]:
    """errors[m] is (runs, 3): rotation [rad], velocity [m/s], position [m] errors at |db| = m."""
    rng = np.random.default_rng(seed)
    params = previo.ImuParams(1.6968e-4, 2.0e-3, 1.9393e-5, 3.0e-3)
    dt = 0.005
    out = {}
    for m in MAGNITUDES:
        err = np.empty((runs, 3))
        for r in range(runs):
            gyro = rng.normal(size=(samples, 3))
            acc = rng.normal(size=(samples, 3)) + [0.0, 0.0, params.gravity]
            ba, bg = rng.normal(scale=0.1, size=3), rng.normal(scale=0.01, size=3)
            dba, dbg = m * random_direction(rng), m * random_direction(rng)
            pim = previo.PreintegratedImu(params, ba, bg)
            pim.integrate_batch(acc, gyro, dt)
            ref = previo.PreintegratedImu(params, ba + dba, bg + dbg)
            ref.integrate_batch(acc, gyro, dt)
            dR, dv, dp = pim.corrected(ba + dba, bg + dbg)
            err[r] = (np.linalg.norm(so3_log(ref.delta_R.T @ dR)), np.linalg.norm(ref.delta_v - dv),
                      np.linalg.norm(ref.delta_p - dp))
        out[m] = err
    return out


def table(errors: dict[float, np.ndarray]) -> str:
    lines = [f"{'|db|':>6s} | {'rotation [rad]':^29s} | {'velocity [m/s]':^29s} | {'position [m]':^29s}",
             f"{'':6s} | " + " | ".join(f"{'median':>9s} {'p95':>9s} {'max':>9s}" for _ in range(3))]
    for m, e in errors.items():
        cells = [f"{np.median(e[:, k]):9.2e} {np.percentile(e[:, k], 95):9.2e} {e[:, k].max():9.2e}" for k in range(3)]
        lines.append(f"{m:6.2f} | " + " | ".join(cells))
    return "\n".join(lines)


def plot(errors: dict[float, np.ndarray], path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    labels = [f"{m:.2f}" for m in errors]
    for k, (ax, title) in enumerate(zip(axes, ("rotation error [rad]", "velocity error [m/s]", "position error [m]"))):
        ax.boxplot([e[:, k] for e in errors.values()], showfliers=False)
        ax.set_xticks(range(1, len(labels) + 1), labels)
        ax.set_xlabel("bias perturbation |db|")
        ax.set_title(title)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
    fig.suptitle("First-order bias update (Forster eq. 36) vs re-integration, 100 samples")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    errors = simulate(args.runs, args.samples, args.seed)
    text = table(errors)
    print(f"Forster Fig. 10: {args.runs} runs per magnitude, {args.samples} samples at 200 Hz\n{text}")
    (out / "forster_fig10.txt").write_text(text + "\n")
    plot(errors, out / "forster_fig10.png")
    print(f"wrote {out / 'forster_fig10.png'} and {out / 'forster_fig10.txt'}")
    return 0
