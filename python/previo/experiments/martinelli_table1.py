"""Martinelli Table I: number of solutions of the Vi-SfM problem from the null space of Xi (Theorem 3).

Every row is regenerated on noise-free motions (previo.init.table1): time-varying acceleration, constant
acceleration, constant speed; representatives of each row's (n_i, N_f) ranges; plus the degenerate layouts
of Properties 2 and 4.
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

from previo.init.table1 import property2_layout, property4_layout, table1_results


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--tol", type=float, default=1e-9, help="relative singular-value threshold (default: %(default)s)")


def run(args) -> int:
    rows = table1_results()
    print("martinelli-table1: number of solutions from N(Xi) (Theorem 3)")
    head = f"{'Table I row':64s} {'motion':22s} {'n_i':>3s} {'N_f':>3s} {'dim N':>5s} {'|Pi n|':>8s} {'ours':>9s} {'paper':>9s}"
    print(head)
    print("-" * len(head))
    ok = 0
    for row, kind, ni, nf, r in rows:
        pin = f"{r.gravity_component:.3f}" if r.nullity == 1 else "-"
        ok += r.count == row.paper
        print(f"{row.label:64s} {kind:22s} {ni:3d} {nf:3d} {r.nullity:5d} {pin:>8s} {r.count:>9s} {row.paper:>9s}")
    print(f"{ok}/{len(rows)} cases agree with Table I")
    print("\nDegenerate layouts (Properties 2 and 4): dim N(Xi) = 1 only in general position")
    layouts = [("Property 2, n_i=3, N_f=2, general", property2_layout(None)),
               ("Property 2, motion in the plane of both features", property2_layout("span")),
               ("Property 2, p(t_3) on the line through both features", property2_layout("parallel")),
               ("Property 4, n_i=4, N_f=1, general", property4_layout(False)),
               ("Property 4, motion and feature coplanar", property4_layout(True))]
    for name, r in layouts:
        print(f"{name:56s} dim N = {r.nullity}  {r.count:9s} {r.reason.split(';')[-1].strip() if r.nullity > 1 else ''}")
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4))
    for row, kind, ni, nf, r in rows:
        sv = r.singular_values / r.singular_values[0]
        ax.semilogy(np.arange(sv.size), np.maximum(sv, 1e-18), ".-", lw=0.6, alpha=0.6)
    ax.axhline(args.tol, color="r", ls="--", label="null threshold")
    ax.set_xlabel("singular value index")
    ax.set_ylabel("sigma_k / sigma_max")
    ax.set_title("Singular values of Xi for every Table I case")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "martinelli_table1.png", dpi=120)
    print(f"wrote {out / 'martinelli_table1.png'}")
    return 0 if ok == len(rows) else 1
