"""Liu Fig. 5 (section 4.2): one-off vs incremental initialization of the preintegrated VIN, final error vs length.

One-off (Fig. 5a): all frames initialized at once by dead reckoning from the first true pose and velocity
with zero biases, then one solve. Incremental (Fig. 5b): frames introduced one at a time, each initialized
by the IMU prediction from the current estimate of the previous frame, the whole problem solved after each
(one pass over the longest sequence; the error after n frames is that of the estimate of those n frames).
Both see the same data: the one-off runs use the first n frames of the longest sequence.
Same sequence and solver as liu-table1, zero initial biases and, for both, a prior on the first biases
(estimators.BIAS_PRIOR: with two or three frames the biases are not observable); manifold by default.
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

from previo.liu import frame_errors, make_sequence, solve_incremental, solve_one_off
from previo.liu.estimators import BIAS_PRIOR


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--lengths", default="10,20,40,80", help="sequence lengths in frames (default: %(default)s)")
    p.add_argument("--samples-per-frame", type=int, default=10, help="IMU samples per frame K (default: %(default)s)")
    p.add_argument("--method", choices=("manifold", "euler"), default="manifold")


def run_fig5(lengths: list[int], K: int, seed: int, method: str, log=print) -> list[dict]:
    seq = make_sequence(max(lengths), K, seed=seed)
    incremental = {}

    def on_frame(n, states):
        if n in lengths:
            incremental[n] = frame_errors(seq, states)
            log(f"  incremental, {n} frames: position RMSE {incremental[n]['position']:.4g} m", flush=True)

    solve_incremental(seq, method, on_frame=on_frame, bias_prior=BIAS_PRIOR)
    rows = []
    for n in lengths:
        e = solve_one_off(seq.head(n), method, bias_prior=BIAS_PRIOR)
        log(f"  one-off, {n} frames: position RMSE {e.errors['position']:.4g} m ({e.reports[0].status})", flush=True)
        rows.append({"frames": n, "one_off": e.errors, "one_off_status": str(e.reports[0].status).split(".")[-1],
                         "incremental": incremental[n]})
    return rows


def format_table(rows: list[dict]) -> str:
    lines = [f"{'frames':>6} {'one-off pos [m]':>16} {'rot [deg]':>10} {'status':>15} {'incremental pos [m]':>20} {'rot [deg]':>10}"]
    for r in rows:
        lines.append(f"{r['frames']:>6} {r['one_off']['position']:>16.4g} {np.degrees(r['one_off']['rotation']):>10.4g} "
                     f"{r['one_off_status']:>15} {r['incremental']['position']:>20.4g} "
                     f"{np.degrees(r['incremental']['rotation']):>10.4g}")
    return "\n".join(lines)


def plot(rows: list[dict], path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = [r["frames"] for r in rows]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.semilogy(n, [r["one_off"]["position"] for r in rows], "o-", label="one-off (dead reckoning)")
    ax.semilogy(n, [r["incremental"]["position"] for r in rows], "s-", label="incremental")
    ax.set_xlabel("image frames")
    ax.set_ylabel("position RMSE [m]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lengths = sorted({int(x) for x in args.lengths.split(",")})
    if lengths[0] < 2:
        raise SystemExit("--lengths: every length must be >= 2 frames")
    print(f"Liu Fig. 5: seed {args.seed}, K = {args.samples_per_frame}, {args.method} preintegration")
    rows = run_fig5(lengths, args.samples_per_frame, args.seed, args.method)
    text = format_table(rows)
    print(text)
    (out / "liu_fig5.txt").write_text(text + "\n")
    plot(rows, out / "liu_fig5.png")
    print(f"wrote {out / 'liu_fig5.png'} and {out / 'liu_fig5.txt'}")
    return 0
