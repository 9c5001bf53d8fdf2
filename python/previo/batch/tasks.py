"""Batch tasks: what a worker runs. `simulate_dataset` writes a simulated scenario as `previo sim` does;
`run_task` is one `previo run` (previo.pipeline.run_dataset) into DIR/tasks/<id>/run and its evaluation
against the dataset's ground truth (online: trajectory_causal.txt, final: trajectory.txt). Both return a
JSON-ready record and never raise: an error is recorded in it."""

from __future__ import annotations

import glob
import hashlib
import json
import os
import shutil
import socket
import time
import traceback

from previo.batch.status import TaskStatus

# Each worker runs one task at a time on one core: no thread pools in numpy's BLAS, OpenMP or OpenCV.
SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def task_key(identity: dict, config: dict, repeat: int, eval_options: dict, version: str) -> str:
    """What makes a task's result: the dataset, the resolved config, the seed (in the identity), the repeat,
    the evaluation options and the previo version."""
    blob = json.dumps({"dataset": identity, "config": config, "repeat": repeat, "eval": eval_options,
                       "previo": version}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def write_json(path, data) -> None:
    """Atomically (a reader never sees half a file)."""
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=1)
    os.replace(tmp, path)


def _single_thread() -> dict:
    """OpenCV on one thread; returns the thread settings the worker runs with (recorded)."""
    import cv2

    cv2.setNumThreads(1)
    return {**{k: os.environ.get(k) for k in SINGLE_THREAD_ENV}, "opencv": cv2.getNumThreads()}


def _error(e: BaseException) -> dict:
    return {"error": f"{type(e).__name__}: {e}", "traceback": traceback.format_exc()}


def simulate_dataset(job: dict) -> dict:
    """job: {"dataset": DatasetSpec fields, "path": where}. Writes the EuRoC folder (mav0 with tracks and
    truth) into a temporary folder renamed to `path` when complete."""
    from previo import __version__

    out = job["path"]
    rec = {"path": out, "error": None, "host": socket.gethostname(), "previo_version": __version__}
    if os.path.isdir(os.path.join(out, "mav0")):
        return rec
    ds = job["dataset"]
    tmp = f"{out}.tmp{os.getpid()}"
    try:
        _single_thread()
        from previo.datasets import write_euroc
        from previo.sim import scenario, simulate

        for old in glob.glob(f"{glob.escape(out)}.tmp*"):  # left by an interrupted batch
            shutil.rmtree(old, ignore_errors=True)
        data = simulate(scenario(ds["scenario"], seed=ds["seed"], duration=ds["duration"]),
                        imu_noise=ds["imu_noise"], camera_noise=ds["camera_noise"])
        write_euroc(data, tmp)
        os.replace(tmp, out)
    except Exception as e:  # noqa: BLE001 - recorded; the tasks on this dataset fail with it
        shutil.rmtree(tmp, ignore_errors=True)
        rec.update(_error(e))
    return rec


def _note_attempt(task_dir: str) -> int:
    """Appends this attempt (host, pid, start) to started.json; returns the attempt number (1, 2, ...)."""
    path = os.path.join(task_dir, "started.json")
    try:
        with open(path, encoding="utf-8") as f:
            attempts = json.load(f)
    except (FileNotFoundError, ValueError):
        attempts = []
    attempts.append({"host": socket.gethostname(), "pid": os.getpid(), "start": time.time()})
    write_json(path, attempts)
    return len(attempts)


def _run_numbers(summary: dict) -> dict:
    keep = ("status", "stopped", "keyframes", "reinitializations", "imu_only_frames", "wall_s", "cpu_s", "data_s")
    return {**{k: summary.get(k) for k in keep}, "frames": summary.get("frames"), "timing": summary.get("timing")}


def _evaluate(run_dir: str, groundtruth: str, task: dict) -> dict:
    from previo.eval import ate, load_trajectory, rpe
    from previo.eval.metrics import metrics_dict

    ref = load_trajectory(groundtruth)
    window = task["dataset"]["window"]
    window = tuple(window) if window else None
    ev = task["eval"]
    out = {}
    for name, file in (("final", "trajectory.txt"), ("online", "trajectory_causal.txt")):
        est = load_trajectory(os.path.join(run_dir, file))
        a = ate(est, ref, align=ev["align"], window=window, max_diff=ev["max_diff"])
        segments = rpe(est, ref, max_diff=ev["max_diff"], window=window, align=ev["align"])
        out[name] = metrics_dict(a, segments, window, ev["align"])
    return out


def run_task(task: dict) -> dict:
    """One task (a dict made by previo.batch.plan): run, evaluate, return the record."""
    start = time.perf_counter()
    from previo import __version__

    rec = {"id": task["id"], "key": task["key"], "status": TaskStatus.FAILED, "error": None, "traceback": None,
           "attempts": _note_attempt(task["dir"]), "host": socket.gethostname(), "pid": os.getpid(),
           "previo_version": __version__, "run": None, "final": None, "online": None}
    try:
        if __version__ != task["version"]:
            raise RuntimeError(f"this worker has previo {__version__}, the batch {task['version']}")
        if task.get("data_error"):
            raise RuntimeError(f"dataset not prepared: {task['data_error']}")
        rec["threads"] = _single_thread()
        from previo.pipeline import PipelineConfig, run_dataset

        ds = task["dataset"]
        run_dir = os.path.join(task["dir"], "run")
        shutil.rmtree(run_dir, ignore_errors=True)  # an earlier attempt's partial output
        result, summary = run_dataset(task["data_path"], run_dir, PipelineConfig.from_dict(task["config"]),
                                      ds["imu_yaml"], ds["calib"], ds["groundtruth"])
        rec["run"] = _run_numbers(summary)
        if summary.get("groundtruth"):
            rec.update(_evaluate(run_dir, summary["groundtruth"], task))
        rec["status"] = TaskStatus.STOPPED if result.stopped else TaskStatus.OK
        rec["error"] = f"run stopped early: {result.stopped}" if result.stopped else None
    except Exception as e:  # noqa: BLE001 - the batch goes on; the error is in the record
        rec.update(_error(e))
    rec["task_wall_s"] = time.perf_counter() - start
    return rec
