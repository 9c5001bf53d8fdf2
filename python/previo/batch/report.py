"""`previo report DIR` on a batch directory: DIR/report.html with the medians per dataset and setting, box
plots of the ATE (final and online) and of the timing per dataset and setting, the failures and every task."""

from __future__ import annotations

import html
import os
import pathlib

from previo.batch.results import collect, flat, write_tables
from previo.batch.status import FINISHED, TaskStatus
from previo.batch.summary import HEADER, fmt, groups, summary_rows
from previo.eval.report import _img, _plt, _save


def _boxes(ax, data: list[list[float]], labels: list[str], colors: list[str], legend: list[str]):
    """Grouped boxes: data[g * k + j] is series j of group g; empty series are left out."""
    k = len(colors)
    for j, color in enumerate(colors):
        pos = [g * (k + 1) + j for g in range(len(labels))]
        vals = [data[g * k + j] or [float("nan")] for g in range(len(labels))]
        bp = ax.boxplot(vals, positions=pos, widths=0.8, patch_artist=True, showfliers=True)
        for patch in bp["boxes"]:
            patch.set_facecolor(color)
            patch.set_alpha(0.6)
        ax.plot([], [], color=color, lw=6, alpha=0.6, label=legend[j])
    ax.set_xticks([g * (k + 1) + (k - 1) / 2 for g in range(len(labels))], labels, rotation=20, ha="right",
                  fontsize=8)
    ax.legend(fontsize=8)


def _values(rows, key, scale=1.0):
    return [r[key] * scale for r in rows if r[key] is not None and r["status"] != TaskStatus.FAILED]


def _ate_plot(out: pathlib.Path, grouped) -> str | None:
    plt = _plt()
    by_group: dict[str, list] = {}
    for (group, setting), rs in grouped.items():
        if _values(rs, "ate_final_m"):
            by_group.setdefault(group, []).append((setting, rs))
    if not by_group:
        return None
    fig, axes = plt.subplots(len(by_group), 1, figsize=(11, 3.6 * len(by_group)), squeeze=False)
    for ax, (group, items) in zip(axes[:, 0], by_group.items()):
        data = [v for _, rs in items for v in (_values(rs, "ate_final_m", 100), _values(rs, "ate_online_m", 100))]
        _boxes(ax, data, [s for s, _ in items], ["C0", "C1"], ["final (trajectory.txt)", "online (causal)"])
        ax.set_ylabel("ATE RMSE [cm]")
        n = max(len(rs) for _, rs in items)
        ax.set_title(f"{group}: ATE per setting ({n} task(s) per box at most)")
    return _save(fig, out / "batch_ate.png")


def _timing_plot(out: pathlib.Path, grouped) -> str:
    plt = _plt()
    labels = [f"{g}\n{s}" for g, s in grouped]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, key, title in ((axes[0], "run_cpu_s", "run: CPU time of the pipeline loop [s]"),
                           (axes[1], "task_wall_s", "task wall time (run + evaluation) [s]")):
        _boxes(ax, [_values(rs, key) for rs in grouped.values()], labels, ["C2"], [key])
        ax.set_title(title)
    return _save(fig, out / "batch_timing.png")


def _links(out: pathlib.Path, run_dir: str) -> str:
    files = [n for n in ("log.txt", "run.json") if (out / run_dir / n).exists()]
    return " ".join(f"<a href='{html.escape(run_dir)}/{n}'>{n}</a>" for n in files) or "-"


def _table(header, rows) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def write_batch_report(batch_dir) -> pathlib.Path:
    out = pathlib.Path(batch_dir)
    meta, rows = collect(out)
    write_tables(out, (meta, rows))  # also after an interrupted batch
    flats = [flat(r) for r in rows]
    grouped = groups(rows)
    counts = {s.value: sum(f["status"] == s for f in flats) for s in TaskStatus}
    ran = any(f["status"] in FINISHED for f in flats)
    figs = [f for f in (_ate_plot(out, grouped), _timing_plot(out, grouped)) if f] if ran else []
    cm = lambda v: "-" if v is None else f"{v * 100:.2f}"
    failed = [(html.escape(f["id"]), f["attempts"] or "-", f"<code>{html.escape(str(f['error']))}</code>")
              for f in flats if f["status"] in (TaskStatus.FAILED, TaskStatus.STOPPED)]
    tasks = [(html.escape(f["id"]), f["status"], cm(f["ate_final_m"]), cm(f["ate_online_m"]), fmt(f["rpe_final_pct"]),
              fmt(f["total_ms_per_frame"]), fmt(f["task_wall_s"]),
              _links(out, f["run_dir"])) for f in flats]
    body = (f"<p>spec: {html.escape(str(meta['spec']))}, previo {html.escape(meta['previo_version'])}; "
            f"{len(flats)} tasks: {counts['ok']} ok, {counts['stopped']} stopped early, {counts['failed']} failed, "
            f"{counts['not run']} not run. Tables: <a href='results.csv'>results.csv</a>, "
            f"<a href='results.json'>results.json</a>.</p>"
            "<h2>Medians per dataset and setting</h2>" + _table(HEADER, [[fmt(v) for v in r] for r in summary_rows(rows)])
            + "<h2>Plots</h2>" + "".join(_img(out, f) for f in figs))
    if failed:
        body += "<h2>Failed or stopped early</h2>" + _table(("task", "attempts", "error"), failed)
    body += "<h2>Tasks</h2>" + _table(("task", "status", "ATE final [cm]", "ATE online [cm]", "RPE final [%]",
                                       "ms / frame", "task [s]", "run"), tasks)
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>previo batch: {html.escape(out.name)}</title>"
            "<style>body{font-family:sans-serif;max-width:1150px;margin:auto}th{text-align:left;padding-right:1em}"
            "td{font-family:monospace;padding-right:1em}</style></head>"
            f"<body><h1>previo batch: {html.escape(os.fspath(out))}</h1>{body}</body></html>")
    path = out / "report.html"
    path.write_text(page)
    return path
