"""`previo report DIR`: a self-contained HTML page (PNG plots embedded) for a run directory.

A run directory (written by `previo run`, layout in docs/pipeline.md) holds trajectory.txt (TUM),
states.csv (EuRoC state columns: t_ns, p, q, v, b_g, b_a), timing.csv (t_ns and per-stage ms),
run.json (summary; `groundtruth` names the reference file when there is one). The report shows the
trajectory against ground truth (top and side views), the position error over time, the per-stage
timing histogram and the bias estimates against the ground truth's biases.
"""

from __future__ import annotations

import base64
import html
import json
import pathlib

import numpy as np

from previo.datasets import read_euroc_groundtruth
from previo.eval.metrics import align_trajectory, ate, load_trajectory


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: pathlib.Path) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    _plt().close(fig)
    return path.name


def _trajectory_plot(out, est, ref):
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, (i, j, name) in zip(axes, ((0, 1, "top view (x-y)"), (0, 2, "side view (x-z)"))):
        if ref is not None:
            ax.plot(ref.p[:, i], ref.p[:, j], "k-", lw=1, label="ground truth")
        ax.plot(est.p[:, i], est.p[:, j], "C0-", lw=1, label="previo")
        ax.set_title(name)
        ax.set_xlabel("xyz"[i] + " [m]")
        ax.set_ylabel("xyz"[j] + " [m]")
        ax.axis("equal")
        ax.legend(loc="best", fontsize=8)
    return _save(fig, out / "trajectory.png")


def _error_plot(out, res):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(11, 3))
    ax.plot(res.t_s, res.errors * 100, "C3-", lw=1)
    ax.set_xlabel("time after first ground-truth stamp [s]")
    ax.set_ylabel("position error [cm]")
    ax.set_title(f"position error after {res.alignment} alignment (rmse {res.rmse * 100:.2f} cm)")
    return _save(fig, out / "error.png")


def _timing_plot(out, timing):
    plt = _plt()
    names = [n for n in timing.dtype.names if n != "t_ns"]
    fig, ax = plt.subplots(figsize=(11, 3.2))
    for k, n in enumerate(names):
        v = timing[n][np.isfinite(timing[n])]
        if v.size:
            ax.hist(v, bins=50, alpha=0.6, color=f"C{k}", label=f"{n}: median {np.median(v):.2f} ms")
    ax.set_xlabel("time per frame [ms]")
    ax.set_ylabel("frames")
    ax.legend(fontsize=8)
    ax.set_title("per-stage timing")
    return _save(fig, out / "timing.png")


def _bias_plot(out, states, ref):
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.5))
    t0 = (ref.t_ns[0] if ref is not None else states.t_ns[0])
    for ax, name, est_b, ref_b in ((axes[0], "gyro bias [rad/s]", states.b_g, ref.b_g if ref is not None else None),
                                   (axes[1], "accel bias [m/s^2]", states.b_a, ref.b_a if ref is not None else None)):
        for k in range(3):
            ax.plot((states.t_ns - t0) * 1e-9, est_b[:, k], f"C{k}-", lw=1, label="xyz"[k])
            if ref_b is not None and np.isfinite(ref_b).all():
                ax.plot((ref.t_ns - t0) * 1e-9, ref_b[:, k], f"C{k}--", lw=1)
        ax.set_title(name + (" (dashed: ground truth)" if ref_b is not None else ""))
        ax.set_xlabel("time [s]")
        ax.legend(fontsize=8)
    return _save(fig, out / "biases.png")


def _img(out: pathlib.Path, name: str) -> str:
    data = base64.b64encode((out / name).read_bytes()).decode()
    return f'<img src="data:image/png;base64,{data}" alt="{name}" style="max-width:100%">'


def write_report(run_dir, groundtruth=None, align: str = "se3") -> pathlib.Path:
    """Writes DIR/report.html and its PNGs; returns the HTML path."""
    out = pathlib.Path(run_dir)
    traj_path = out / "trajectory.txt"
    if not traj_path.exists():
        raise FileNotFoundError(f"{traj_path} not found: is {out} a `previo run` output directory?")
    info = json.loads((out / "run.json").read_text()) if (out / "run.json").exists() else {}
    est = load_trajectory(traj_path)
    gt_path = groundtruth or info.get("groundtruth")
    ref = load_trajectory(gt_path) if gt_path else None
    sections = []
    res = None
    if ref is not None:
        res = ate(est, ref, align=align)
        sections.append(("Accuracy", f"<p>{html.escape(res.summary())}</p>"))
        est_plot = align_trajectory(est, ref, align)
    else:
        est_plot = est
        sections.append(("Accuracy", "<p>no ground truth: trajectory only</p>"))
    figs = [_trajectory_plot(out, est_plot, ref)]
    if res is not None:
        figs.append(_error_plot(out, res))
    if (out / "timing.csv").exists():
        timing = np.genfromtxt(out / "timing.csv", delimiter=",", names=True)
        if timing.size:
            figs.append(_timing_plot(out, np.atleast_1d(timing)))
    if (out / "states.csv").exists():
        states = read_euroc_groundtruth(out / "states.csv")
        if states.b_g is not None:
            figs.append(_bias_plot(out, states, ref))
    summary = "".join(f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(json.dumps(v) if isinstance(v, (dict, list)) else str(v))}</td></tr>"
                      for k, v in info.items())
    body = "".join(f"<h2>{h}</h2>{c}" for h, c in sections)
    body += f"<h2>Run</h2><table>{summary}</table>" if summary else ""
    body += "<h2>Plots</h2>" + "".join(_img(out, f) for f in figs)
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>previo report: {html.escape(out.name)}</title>"
            "<style>body{font-family:sans-serif;max-width:1150px;margin:auto}th{text-align:left;padding-right:1em}"
            "td{font-family:monospace}</style></head>"
            f"<body><h1>previo report: {html.escape(str(out))}</h1>{body}</body></html>")
    path = out / "report.html"
    path.write_text(page)
    return path
