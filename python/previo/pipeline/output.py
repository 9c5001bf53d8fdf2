"""The run directory of `previo run` (layout in docs/pipeline.md; previo.eval.report reads it):

trajectory.txt          camera-rate poses, TUM: each frame's keyframe at its final fixed-lag estimate,
                        IMU-propagated to the frame (what `previo eval` and `previo report` use)
trajectory_causal.txt   the online estimate at each frame (as it was output while running), TUM
keyframes.txt           the keyframe trajectory (final fixed-lag estimates), TUM
states.csv              per frame of trajectory.txt: t_ns, p, q, v, b_g, b_a (EuRoC state columns)
frames.csv              per posed frame: t_ns, status (tracking / imu_only), keyframe, segment
timing.csv              per processed frame: t_ns, load_ms, frontend_ms, backend_ms, total_ms (NaN: not run)
config.yaml             the effective configuration
log.txt                 the log
run.json                summary: dataset, input, IMU noise source, ground truth, status, counts,
                        segments (initializations), events, timing medians, real-time factor
"""

from __future__ import annotations

import json
import os

import numpy as np

from previo.datasets import Trajectory, write_euroc_groundtruth, write_tum
from previo.geometry.rotations import rot_to_quat
from previo.pipeline.config import PipelineConfig, write_config
from previo.pipeline.runner import FrameStatus, RunResult

# What write_run and `previo report` put in a run directory: a directory holding only these is a previo
# run, which a new run into it replaces whole (docs/pipeline.md, "Run directory").
RUN_DIR_FILES = frozenset({"trajectory.txt", "trajectory_causal.txt", "keyframes.txt", "states.csv", "frames.csv",
                           "timing.csv", "config.yaml", "log.txt", "run.json", "report.html", "trajectory.png",
                           "error.png", "timing.png", "biases.png"})


def check_run_dir(out_dir) -> list[str]:
    """Checks `--out` before any work: a new or empty directory gives [], a previous run directory the
    files to replace; a file, a directory that cannot be made, or one holding anything else is refused."""
    out = os.fspath(out_dir)
    if os.path.exists(out) and not os.path.isdir(out):
        raise ValueError(f"--out {out} is a file, not a directory: give a directory for the run")
    if not os.path.isdir(out):
        parent = os.path.dirname(os.path.abspath(out))
        while not os.path.exists(parent):
            parent = os.path.dirname(parent)
        if not os.path.isdir(parent) or not os.access(parent, os.W_OK | os.X_OK):
            raise ValueError(f"--out {out}: cannot create the directory ({parent} is not a writable directory)")
        return []
    entries = sorted(os.listdir(out))
    foreign = [e for e in entries if e not in RUN_DIR_FILES or not os.path.isfile(os.path.join(out, e))]
    if entries and (foreign or not {"run.json", "log.txt"} & set(entries)):
        shown = foreign or entries
        raise ValueError(f"--out {out} is not empty and is not a previo run directory (it holds "
                         f"{', '.join(shown[:5])}{', ...' if len(shown) > 5 else ''}): give a new or empty "
                         "directory, or the directory of a previous run to replace it")
    return entries


def replace_run_dir(out_dir, previous: list[str]) -> None:
    """Removes the previous run's files found by check_run_dir, so that no old plot or report is left
    beside the new run, and makes the directory."""
    for name in previous:
        os.remove(os.path.join(out_dir, name))
    os.makedirs(out_dir, exist_ok=True)


def _gt(t_ns, states) -> Trajectory:
    if not states:
        z = np.zeros((0, 3))
        return Trajectory(np.zeros(0, np.int64), z, np.zeros((0, 4)), z, z, z)
    return Trajectory(np.asarray(t_ns, np.int64), np.array([x.p for x in states]),
                       rot_to_quat(np.array([x.R for x in states])), np.array([x.v for x in states]),
                       np.array([x.bias_gyro for x in states]), np.array([x.bias_acc for x in states]))


def _median(values) -> float | None:
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else None


def _p95(values) -> float | None:
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return float(np.percentile(v, 95)) if v.size else None


def timing_summary(result: RunResult) -> dict:
    """Medians [ms] of the front-end per frame, the back-end per keyframe and the whole per frame; the
    online update of each posed frame (its back-end time: a keyframe's window solve, or the refinement of
    a frame between keyframes) as median and 95th percentile."""
    t = np.array(result.timing, float).reshape(-1, 5)
    kf = {f.t_ns for f in result.frames if f.keyframe}
    posed = {f.t_ns for f in result.frames}
    is_kf = np.array([int(r[0]) in kf for r in result.timing], bool) if result.timing else np.zeros(0, bool)
    is_posed = np.array([int(r[0]) in posed for r in result.timing], bool) if result.timing else np.zeros(0, bool)
    return {"load_ms_per_frame": _median(t[:, 1]), "frontend_ms_per_frame": _median(t[:, 2]),
            "backend_ms_per_keyframe": _median(t[is_kf, 3]), "backend_ms_per_frame": _median(t[:, 3]),
            "refine_ms_per_frame": _median(t[is_posed & ~is_kf, 3]),
            "online_update_ms_median": _median(t[is_posed, 3]), "online_update_ms_p95": _p95(t[is_posed, 3]),
            "total_ms_per_frame": _median(t[:, 4]), "realtime_factor": result.realtime_factor,
            "realtime_factor_cpu": result.realtime_factor_cpu}


def write_run(out_dir, result: RunResult, smoothed: list, config: PipelineConfig, info: dict,
              log_lines: list[str]) -> dict:
    """Writes the run directory; returns the run.json summary."""
    os.makedirs(out_dir, exist_ok=True)
    t = [f.t_ns for f in result.frames]
    write_tum(os.path.join(out_dir, "trajectory.txt"), _gt(t, smoothed))
    write_euroc_groundtruth(os.path.join(out_dir, "states.csv"), _gt(t, smoothed))
    write_tum(os.path.join(out_dir, "trajectory_causal.txt"), _gt(t, [f.causal for f in result.frames]))
    kf_t = [k for s in result.segments for k in s.keyframe_t_ns]
    write_tum(os.path.join(out_dir, "keyframes.txt"), _gt(kf_t, [x for s in result.segments for x in s.smoothed]))
    with open(os.path.join(out_dir, "frames.csv"), "w", encoding="utf-8") as f:
        f.write("t_ns,status,keyframe,segment\n")
        f.writelines(f"{r.t_ns},{r.status.value},{int(r.keyframe)},{r.segment}\n" for r in result.frames)
    with open(os.path.join(out_dir, "timing.csv"), "w", encoding="utf-8") as f:
        f.write("t_ns,load_ms,frontend_ms,backend_ms,total_ms\n")
        f.writelines(f"{int(r[0])}," + ",".join(f"{x:.4f}" for x in r[1:]) + "\n" for r in result.timing)
    write_config(os.path.join(out_dir, "config.yaml"), config)
    with open(os.path.join(out_dir, "log.txt"), "w", encoding="utf-8") as f:
        f.writelines(line + "\n" for line in log_lines)
    summary = dict(info)
    summary.update({
        "status": "stopped" if result.stopped else "complete",
        "stopped": result.stopped,
        "frames": result.counts,
        "keyframes": len(kf_t),
        "segments": [{"t0_ns": s.t0_ns, "method": s.method, "keyframes": len(s.keyframe_t_ns), "resets": s.resets}
                     for s in result.segments],
        "reinitializations": max(0, len(result.segments) - 1),
        "imu_only_frames": sum(f.status == FrameStatus.IMU_ONLY for f in result.frames),
        "events": result.events,
        "timing": timing_summary(result),
        "wall_s": result.wall_s,
        "cpu_s": result.cpu_s,
        "data_s": result.data_s,
    })
    with open(os.path.join(out_dir, "run.json"), "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=2)
    return summary
