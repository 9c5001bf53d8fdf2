"""The batch's results table: one row per task of DIR/batch.json with its record (DIR/tasks/<id>/result.json),
written as DIR/results.csv (flat columns, SI units) and DIR/results.json (the full records)."""

from __future__ import annotations

import csv
import json
import os

from previo.batch.status import TaskStatus
from previo.batch.tasks import write_json

COLUMNS = ["id", "dataset", "group", "seed", "setting", "repeat", "status", "error",
           "ate_final_m", "ate_online_m", "rpe_final_pct", "rpe_online_pct", "poses",
           "frames_processed", "frames_posed", "keyframes", "reinitializations",
           "run_wall_s", "run_cpu_s", "realtime_factor", "total_ms_per_frame", "backend_ms_per_keyframe",
           "task_wall_s", "attempts", "host", "run_dir"]


def is_batch_dir(path) -> bool:
    return os.path.isfile(os.path.join(os.fspath(path), "batch.json"))


def collect(out) -> tuple[dict, list[dict]]:
    """(batch.json, one row per task: the plan's fields and the record's, status 'not run' without one)."""
    out = os.fspath(out)
    with open(os.path.join(out, "batch.json"), encoding="utf-8") as f:
        meta = json.load(f)
    rows = []
    for t in meta["tasks"]:
        try:
            with open(os.path.join(out, "tasks", t["id"], "result.json"), encoding="utf-8") as f:
                rec = json.load(f)
        except (FileNotFoundError, ValueError):
            rec = {"status": TaskStatus.NOT_RUN, "error": None}
        if rec.get("key", t["key"]) != t["key"]:
            rec = {"status": TaskStatus.NOT_RUN, "error": "the record in the task directory is of another spec"}
        rows.append({**rec, **t, "run_dir": os.path.join("tasks", t["id"], "run")})
    return meta, rows


def _drift(metrics) -> float | None:
    """Mean RPE drift over the segment lengths [% of the length]."""
    segs = metrics and metrics["rpe"]["segments"]
    return sum(s["percent"] for s in segs) / len(segs) if segs else None


def flat(row: dict) -> dict:
    run = row.get("run") or {}
    frames, timing = run.get("frames") or {}, run.get("timing") or {}
    final, online = row.get("final"), row.get("online")
    return {"id": row["id"], "dataset": row["dataset"], "group": row["group"], "seed": row["seed"],
            "setting": row["setting"], "repeat": row["repeat"], "status": row["status"], "error": row.get("error"),
            "ate_final_m": final and final["ate"]["rmse"], "ate_online_m": online and online["ate"]["rmse"],
            "rpe_final_pct": _drift(final), "rpe_online_pct": _drift(online), "poses": final and final["ate"]["n"],
            "frames_processed": frames.get("processed"), "frames_posed": frames.get("posed"),
            "keyframes": run.get("keyframes"), "reinitializations": run.get("reinitializations"),
            "run_wall_s": run.get("wall_s"), "run_cpu_s": run.get("cpu_s"),
            "realtime_factor": timing.get("realtime_factor"), "total_ms_per_frame": timing.get("total_ms_per_frame"),
            "backend_ms_per_keyframe": timing.get("backend_ms_per_keyframe"), "task_wall_s": row.get("task_wall_s"),
            "attempts": row.get("attempts"), "host": row.get("host"), "run_dir": row["run_dir"]}


def write_tables(out, collected: tuple[dict, list[dict]]) -> None:
    meta, rows = collected
    out = os.fspath(out)
    tmp = os.path.join(out, "results.csv.tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else v) for k, v in flat(r).items()})
    os.replace(tmp, os.path.join(out, "results.csv"))
    write_json(os.path.join(out, "results.json"), {"batch": {k: v for k, v in meta.items() if k != "tasks"},
                                                   "tasks": [{k: v for k, v in r.items() if k != "traceback"}
                                                             for r in rows]})
