"""`previo report DIR`: a self-contained HTML page (PNG plots embedded) for a run directory.

A run directory (written by `previo run`, layout in docs/pipeline.md) holds trajectory.txt (TUM),
states.csv (EuRoC state columns: t_ns, p, q, v, b_g, b_a), timing.csv (t_ns and per-stage ms),
run.json (summary; `groundtruth` names the reference file when there is one). The report shows the
trajectory against ground truth (top and side views), the position error over time, what was timed per
frame and per stage, and the bias estimates against the ground truth's biases; the ground truth is cropped
to the estimate's span with a margin (REFERENCE_MARGIN). Times on the plots are seconds after the ground
truth's first stamp, the clock of `previo eval --window`.
"""

from __future__ import annotations

import base64
import html
import json
import pathlib

import numpy as np

from previo.datasets import Trajectory, read_euroc_groundtruth
from previo.eval.metrics import align_trajectory, ate, load_trajectory
from previo.eval.run_table import run_table_rows

# The reference drawn around the estimate: its span plus this fraction of it (at least 1 s) on each side.
REFERENCE_MARGIN = 0.1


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


def crop_reference(ref: Trajectory, est: Trajectory) -> Trajectory:
    """The reference states within the estimate's span widened by REFERENCE_MARGIN (at least 1 s)."""
    t0, t1 = int(est.t_ns[0]), int(est.t_ns[-1])
    m = max(1_000_000_000, int(REFERENCE_MARGIN * (t1 - t0)))
    keep = (ref.t_ns >= t0 - m) & (ref.t_ns <= t1 + m)
    pick = lambda a: None if a is None else a[keep]
    return Trajectory(ref.t_ns[keep], ref.p[keep], ref.q[keep], pick(ref.v), pick(ref.b_g), pick(ref.b_a))


def _trajectory_plot(out, est, ref):
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, (i, j, name) in zip(axes, ((0, 1, "top view (x-y)"), (0, 2, "side view (x-z)"))):
        if ref is not None:  # wide and light under the estimate, so that both show where they coincide
            ax.plot(ref.p[:, i], ref.p[:, j], "-", color="0.7", lw=5, solid_capstyle="round", label="ground truth")
        ax.plot(est.p[:, i], est.p[:, j], "C0-", lw=1.2, label="previo")
        ax.plot(est.p[0, i], est.p[0, j], "o", color="C2", ms=6, label="first pose")
        ax.plot(est.p[-1, i], est.p[-1, j], "s", color="C3", ms=6, label="last pose")
        ax.set_title(name)
        ax.set_xlabel("xyz"[i] + " [m]")
        ax.set_ylabel("xyz"[j] + " [m]")
        ax.axis("equal")
        ax.legend(loc="best", fontsize=8)
    return _save(fig, out / "trajectory.png")


def _error_plot(out, res, online=None):
    """Position error of the final estimate over time, and of the online one (each aligned on its own)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(11, 3))
    if online is not None:
        ax.plot(online.t_s, online.errors * 100, "C1-", lw=0.8, label=f"online (rmse {online.rmse * 100:.2f} cm)")
    ax.plot(res.t_s, res.errors * 100, "C3-", lw=1, label=f"final (rmse {res.rmse * 100:.2f} cm)")
    ax.set_xlabel("time after first ground-truth stamp [s]")
    ax.set_ylabel("position error [cm]")
    ax.set_title(f"position error after {res.alignment} alignment")
    ax.legend(loc="best", fontsize=8)
    return _save(fig, out / "error.png")


def _accuracy_table(res, online) -> str:
    """Online and final ATE side by side: each is compared with its like (an online estimate with peers'
    online outputs, a final one with smoothers'; docs/pipeline.md)."""
    rows = [("online (trajectory_causal.txt): the estimate of each frame when it was made", online),
            ("final (trajectory.txt): after the smoother is done with it", res)]
    cells = "".join(f"<tr><th>{html.escape(name)}</th><td>{r.rmse * 100:.2f}</td><td>{r.median * 100:.2f}</td>"
                    f"<td>{r.max * 100:.2f}</td><td>{r.n}</td></tr>" for name, r in rows if r is not None)
    return (f"<table><tr><th>ATE ({html.escape(res.alignment)} alignment)</th><th>rmse [cm]</th><th>median [cm]</th>"
            f"<th>max [cm]</th><th>poses</th></tr>{cells}</table>")


def _timing_stages(timing, keyframe: np.ndarray | None) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(label, frame stamps, ms) of each stage that ran; the back-end split into keyframes and others."""
    def ran(col, mask=None):
        m = np.isfinite(timing[col]) & (True if mask is None else mask)
        return timing["t_ns"][m], timing[col][m]

    names = timing.dtype.names
    stages = [(label, *ran(col)) for label, col in (("image load", "load_ms"), ("front-end", "frontend_ms"))
              if col in names]
    if "backend_ms" in names:
        if keyframe is not None:
            stages += [("back-end, keyframes", *ran("backend_ms", keyframe)),
                       ("back-end, other frames", *ran("backend_ms", ~keyframe))]
        else:
            stages.append(("back-end", *ran("backend_ms")))
    stages += [(col, *ran(col)) for col in names if col not in ("t_ns", "load_ms", "frontend_ms", "backend_ms",
                                                                 "total_ms")]
    if "total_ms" in names:
        stages.append(("whole frame", *ran("total_ms")))
    return [s for s in stages if s[2].size]


def _timing_plot(out, timing, keyframe, t0_ns):
    """Left: each stage's time per frame along the run; right: median and p95 per stage (log scale)."""
    plt = _plt()
    stages = _timing_stages(timing, keyframe)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 3.6), gridspec_kw={"width_ratios": [3, 2]})
    for k, (label, t, ms) in enumerate(stages):  # the whole frame as a line behind the stages' dots
        whole = label == "whole frame"
        ax.plot((t - t0_ns) * 1e-9, ms, "-" if whole else ".", lw=0.6, ms=3, color="0.6" if whole else f"C{k}",
                label=f"{label} ({ms.size} frames)", zorder=1 if whole else 2)
    ax.set_yscale("log")
    ax.set_xlabel("time after first ground-truth stamp [s]" if t0_ns is not None else "time [s]")
    ax.set_ylabel("time spent [ms]")
    ax.legend(fontsize=7, loc="best")
    missing = [n for n in ("image load", "front-end") if n not in [s[0] for s in stages]]
    ax.set_title("per frame" + (f" ({' and '.join(missing)} not run: feature-track input)" if missing else ""))
    y = np.arange(len(stages))
    med = np.array([np.median(ms) for _, _, ms in stages])
    p95 = np.array([np.percentile(ms, 95) for _, _, ms in stages])
    bx.barh(y, p95, color="0.88")
    bx.barh(y, med, color=["0.6" if s[0] == "whole frame" else f"C{k}" for k, s in enumerate(stages)], height=0.5)
    for k in range(len(stages)):
        bx.text(p95[k], k, f" {med[k]:.3g} / {p95[k]:.3g} ms", va="center", fontsize=7)
    bx.set_yticks(y, [s[0] for s in stages], fontsize=8)
    bx.invert_yaxis()
    bx.set_xscale("log")
    bx.set_xlim(max(min(med.min(), p95.min()) / 2, 1e-3), p95.max() * 30)
    bx.set_xlabel("median (dark) / p95 (light) [ms]")
    bx.set_title("per stage")
    return _save(fig, out / "timing.png")


def _bias_plot(out, states, ref, t0_ns):
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.5))
    for ax, name, est_b, ref_b in ((axes[0], "gyro bias [rad/s]", states.b_g, ref.b_g if ref is not None else None),
                                   (axes[1], "accel bias [m/s^2]", states.b_a, ref.b_a if ref is not None else None)):
        has_ref = ref_b is not None and len(ref_b) and np.isfinite(ref_b).all()
        for k in range(3):
            ax.plot((states.t_ns - t0_ns) * 1e-9, est_b[:, k], f"C{k}-", lw=1, label="xyz"[k])
            if has_ref:
                ax.plot((ref.t_ns - t0_ns) * 1e-9, ref_b[:, k], f"C{k}--", lw=1)
        ax.set_title(name + (" (dashed: ground truth)" if has_ref else ""))
        ax.set_xlabel("time after first ground-truth stamp [s]" if ref is not None else "time after first pose [s]")
        ax.legend(fontsize=8)
    return _save(fig, out / "biases.png")


def _img(out: pathlib.Path, name: str) -> str:
    data = base64.b64encode((out / name).read_bytes()).decode()
    return f'<img src="data:image/png;base64,{data}" alt="{name}" style="max-width:100%">'


def _keyframes(out: pathlib.Path, t_ns: np.ndarray) -> np.ndarray | None:
    """Per timing row: whether that frame was a keyframe (frames.csv), or None without frames.csv."""
    path = out / "frames.csv"
    if not path.exists():
        return None
    rows = np.loadtxt(path, delimiter=",", skiprows=1, usecols=(0, 2), dtype=np.int64, ndmin=2)
    return np.isin(t_ns, rows[rows[:, 1] == 1, 0])


def _table(rows) -> str:
    return "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v).replace(chr(10), '<br>')}</td></tr>"
                   for k, v in rows)


def write_report(run_dir, groundtruth=None, align: str = "se3") -> pathlib.Path:
    """Writes DIR/report.html and its PNGs; returns the HTML path."""
    out = pathlib.Path(run_dir)
    traj_path = out / "trajectory.txt"
    if not traj_path.exists():
        raise FileNotFoundError(f"{traj_path} not found: is {out} a `previo run` output directory?")
    info = json.loads((out / "run.json").read_text()) if (out / "run.json").exists() else {}
    est = load_trajectory(traj_path)
    if len(est.t_ns) == 0:
        raise ValueError(f"{traj_path} holds no pose: nothing to report (see {out / 'log.txt'})")
    gt_path = groundtruth or info.get("groundtruth")
    ref = load_trajectory(gt_path) if gt_path else None
    t0_ns = int(ref.t_ns[0]) if ref is not None else int(est.t_ns[0])
    sections = []
    res = None
    online = None
    if ref is not None:
        res = ate(est, ref, align=align)
        if (out / "trajectory_causal.txt").exists():
            causal = load_trajectory(out / "trajectory_causal.txt")
            online = ate(causal, ref, align=align) if len(causal.t_ns) >= 3 else None
        sections.append(("Accuracy", _accuracy_table(res, online)))
        est_plot = align_trajectory(est, ref, align)
        ref = crop_reference(ref, est)
    else:
        est_plot = est
        sections.append(("Accuracy", "<p>no ground truth: trajectory only</p>"))
    figs = [_trajectory_plot(out, est_plot, ref)]
    if res is not None:
        figs.append(_error_plot(out, res, online))
    if (out / "timing.csv").exists():
        timing = np.atleast_1d(np.genfromtxt(out / "timing.csv", delimiter=",", names=True))
        if timing.size:
            t_ns = np.loadtxt(out / "timing.csv", delimiter=",", skiprows=1, usecols=0, dtype=np.int64, ndmin=1)
            figs.append(_timing_plot(out, timing, _keyframes(out, t_ns), t0_ns))
    if (out / "states.csv").exists():
        states = read_euroc_groundtruth(out / "states.csv")
        if states.b_g is not None:
            figs.append(_bias_plot(out, states, ref, t0_ns))
    rows = run_table_rows(info, int(est.t_ns[0]))
    body = "".join(f"<h2>{h}</h2>{c}" for h, c in sections)
    body += (f"<h2>Run</h2><p>times are seconds after the first pose</p><table>{_table(rows)}</table>"
             if rows else "")
    body += "<h2>Plots</h2>" + "".join(_img(out, f) for f in figs)
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>previo report: {html.escape(out.name)}</title>"
            "<style>body{font-family:sans-serif;max-width:1150px;margin:auto}th{text-align:left;padding-right:1em;"
            "vertical-align:top}</style></head>"
            f"<body><h1>previo report: {html.escape(str(out))}</h1>{body}</body></html>")
    path = out / "report.html"
    path.write_text(page)
    return path
