"""`run_batch(spec, DIR)`: plans the tasks of a spec, skips those DIR already holds finished (same key),
simulates the scenarios' datasets, runs the rest on an executor with a progress bar and writes the results
table (docs/batch.md has the layout of DIR)."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import sys
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

from previo.batch.executors import make_executor
from previo.batch.results import collect, write_tables
from previo.batch.spec import Spec, setting_label
from previo.batch.status import FINISHED, TaskStatus
from previo.batch.tasks import run_task, simulate_dataset, task_key, write_json


def plan(spec: Spec, out: str) -> list[dict]:
    """One task per dataset x grid point x repeat (datasets slowest), as the dicts run_task takes."""
    from previo import __version__

    tasks: list[dict[str, Any]] = []
    settings = spec.settings()
    for ds in spec.datasets:
        data_path = ds.path or os.path.join(out, "data", ds.label)
        for overrides, cfg in settings:
            for r in range(spec.repeats):
                config = cfg.to_dict()
                tid = f"{ds.label}__{setting_label(overrides)}" + (f"__r{r}" if spec.repeats > 1 else "")
                tid = "".join(c if c.isalnum() or c in "._=+-" else "_" for c in tid)
                tasks.append({"id": tid, "dir": os.path.join(out, "tasks", tid),
                              "key": task_key(ds.identity(), config, r, spec.eval, __version__),
                              "dataset": dataclasses.asdict(ds), "group": ds.group, "data_path": data_path,
                              "config": config, "overrides": overrides, "setting": setting_label(overrides),
                              "repeat": r, "eval": spec.eval, "version": __version__})
    dup = sorted(i for i, n in Counter(t["id"] for t in tasks).items() if n > 1)
    if dup:
        raise ValueError(f"{spec.source}: grid values that read the same as a directory name: {dup[:3]}")
    return tasks


def _finished(task: dict) -> bool:
    try:
        with open(os.path.join(task["dir"], "result.json"), encoding="utf-8") as f:
            rec = json.load(f)
    except (FileNotFoundError, ValueError):
        return False
    return rec.get("key") == task["key"] and rec.get("status") in FINISHED


def _line(rec: dict) -> str:
    if rec["status"] == TaskStatus.FAILED:
        return f"failed {rec['id']}: {rec['error']}"
    final = rec.get("final")
    ate = f"ATE {final['ate']['rmse'] * 100:.2f} cm" if final else "no ground truth"
    return f"{rec['status']} {rec['id']}: {ate} ({rec.get('task_wall_s', 0):.1f} s)"


def run_batch(spec: Spec, out, executor: str = "auto", address: str | None = None, workers: int | None = None,
              progress: bool = True, say: Callable[[str], None] = print) -> dict:
    """Runs what is not finished; returns {"tasks", "skipped", "ok", "stopped", "failed", "wall_s"}."""
    from tqdm import tqdm

    start = time.perf_counter()
    out = os.path.abspath(os.fspath(out))
    os.makedirs(os.path.join(out, "tasks"), exist_ok=True)
    tasks = plan(spec, out)
    write_json(os.path.join(out, "batch.json"), {
        "spec": spec.source, "previo_version": tasks[0]["version"], "eval": spec.eval, "grid": spec.grid,
        "tasks": [{k: t[k] for k in ("id", "key", "group", "setting", "overrides", "repeat")}
                  | {"dataset": t["dataset"]["label"], "seed": t["dataset"]["seed"]} for t in tasks]})
    todo = [t for t in tasks if not _finished(t)]
    counts: dict[str, Any] = {"tasks": len(tasks), "skipped": len(tasks) - len(todo), "ok": 0, "stopped": 0, "failed": 0}
    if counts["skipped"]:
        say(f"{counts['skipped']} of {len(tasks)} tasks finished before (same key): skipped")
    for t in todo:  # a fresh directory: no partial output of an interrupted run stays
        shutil.rmtree(t["dir"], ignore_errors=True)
        os.makedirs(t["dir"])
        write_json(os.path.join(t["dir"], "task.json"), t)
    try:
        if todo:
            ex = make_executor(executor, address, workers, say)
            try:
                say(f"{len(todo)} task(s) on {ex.name}")
                _prepare_data(ex, todo, say)
                _run(ex, todo, counts, progress, say, tqdm)
            finally:
                ex.close()
    finally:  # also when interrupted: the table holds what finished
        write_tables(out, collect(out))
    counts["wall_s"] = time.perf_counter() - start
    return counts


def _prepare_data(ex, todo: list[dict], say) -> None:
    """Simulates each scenario seed the tasks need once (DIR/data/<label>); a failure goes to its tasks."""
    jobs = {t["data_path"]: {"dataset": t["dataset"], "path": t["data_path"]} for t in todo
            if t["dataset"]["scenario"] is not None and not os.path.isdir(os.path.join(t["data_path"], "mav0"))}
    if not jobs:
        return
    os.makedirs(os.path.dirname(next(iter(jobs))), exist_ok=True)
    say(f"simulating {len(jobs)} dataset(s) into {os.path.dirname(next(iter(jobs)))}")
    errors = {}
    job_list = list(jobs.values())

    def done(i, rec, crash):
        err = crash or rec["error"]
        if err:
            errors[job_list[i]["path"]] = f"simulating {job_list[i]['dataset']['label']}: {err}"

    ex.map(simulate_dataset, job_list, done)
    for t in todo:
        if t["data_path"] in errors:
            t["data_error"] = errors[t["data_path"]]


def _run(ex, todo: list[dict], counts: dict, progress: bool, say, tqdm) -> None:
    bar = tqdm(total=len(todo), desc="previo batch", unit="task", disable=not progress, leave=False,
               bar_format="{desc}: {n_fmt}/{total_fmt} done{postfix} |{bar}| {elapsed} elapsed, {remaining} left")
    bar.set_postfix_str("0 failed")

    def done(i, rec, crash):
        t = todo[i]
        if rec is None:
            rec = {"id": t["id"], "key": t["key"], "status": TaskStatus.FAILED, "error": crash, "attempts": 2}
        write_json(os.path.join(t["dir"], "result.json"), rec)
        counts[rec["status"]] += 1
        bar.set_postfix_str(f"{counts['failed']} failed", refresh=False)
        bar.update(1)
        if progress:
            bar.write(_line(rec), file=sys.stderr)  # above the bar
        else:
            say(_line(rec))

    try:
        ex.map(run_task, todo, done)
    finally:
        bar.close()
