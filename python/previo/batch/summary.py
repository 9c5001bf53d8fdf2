"""Per dataset and setting: the medians over seeds and repeats (the table `previo batch` prints and the
report shows)."""

from __future__ import annotations

import statistics

from previo.batch.results import flat
from previo.batch.status import FINISHED, TaskStatus

HEADER = ("dataset", "setting", "ok", "failed", "ATE final [cm]", "ATE online [cm]", "RPE final [%]",
          "ms / frame", "task [s]")


def groups(rows: list[dict]) -> dict[tuple[str, str], list[dict]]:
    """(dataset group, setting) -> flat rows, in plan order."""
    out: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        f = flat(r)
        out.setdefault((f["group"], f["setting"]), []).append(f)
    return out


def _median(rows, key, scale=1.0):
    v = [r[key] for r in rows if r[key] is not None]
    return statistics.median(v) * scale if v else None


def summary_rows(rows: list[dict]) -> list[tuple]:
    out = []
    for (group, setting), rs in groups(rows).items():
        ok = [r for r in rs if r["status"] in FINISHED]
        out.append((group, setting, len(ok), sum(r["status"] == TaskStatus.FAILED for r in rs),
                    _median(ok, "ate_final_m", 100), _median(ok, "ate_online_m", 100), _median(ok, "rpe_final_pct"),
                    _median(ok, "total_ms_per_frame"), _median(ok, "task_wall_s")))
    return out


def fmt(v) -> str:
    return "-" if v is None else f"{v:.2f}" if isinstance(v, float) else str(v)


def summary_table(rows: list[dict]) -> str:
    """Medians over the tasks that ran (ok or stopped early) of each dataset and setting."""
    body = [tuple(fmt(v) for v in r) for r in summary_rows(rows)]
    widths = [max(len(h), *(len(r[i]) for r in body)) if body else len(h) for i, h in enumerate(HEADER)]
    lines = ["  ".join(h.ljust(w) if i < 2 else h.rjust(w) for i, (h, w) in enumerate(zip(HEADER, widths)))]
    lines += ["  ".join(v.ljust(w) if i < 2 else v.rjust(w) for i, (v, w) in enumerate(zip(r, widths))) for r in body]
    return "\n".join(lines)
