"""`run_dataset`: one `previo run` from a dataset path to a written run directory (docs/pipeline.md)."""

from __future__ import annotations

import os
import warnings
from typing import Any

from previo.datasets.coverage import span_mismatch
from previo.datasets.csvio import progress_bars
from previo.datasets.errors import DatasetError
from previo.pipeline.config import PipelineConfig, load_config
from previo.pipeline.inputs import RunInput, frame_source, num_frames, open_dataset
from previo.pipeline.output import write_run
from previo.pipeline.runner import Pipeline, RunResult, smoothed_states
from previo.pipeline.time_offset import check_time_offset


def open_input(dataset, imu_yaml=None, calib=None, groundtruth=None, progress: bool = False) -> RunInput:
    """Opens a dataset path for a run: its RunInput with the readers' warnings (e.g. a duplicate IMU row
    dropped) collected in `warnings` rather than printed; read progress bars only if `progress`."""
    with warnings.catch_warnings(record=True) as caught, progress_bars(progress):
        warnings.simplefilter("always")
        run = open_dataset(dataset, imu_yaml, calib, groundtruth)
    run.warnings = list(dict.fromkeys(str(w.message) for w in caught))
    return run


def run_dataset(dataset, out_dir, config: PipelineConfig | str | None = None, imu_yaml=None, calib=None,
                groundtruth=None, progress: bool = False, echo=None) -> tuple[RunResult, dict]:
    """Runs the pipeline on `dataset` (a path, or a RunInput from open_input) and writes out_dir.
    echo(line): also receives every log line (the command prints them). Returns (result, run.json dict)."""
    cfg = config if isinstance(config, PipelineConfig) else load_config(config)
    run = dataset if isinstance(dataset, RunInput) else open_input(dataset, imu_yaml, calib, groundtruth, progress)
    load_warnings = run.warnings
    lines: list[str] = []

    bar = None

    def log(msg: str) -> None:
        lines.append(msg)
        if bar is not None:
            bar.write(msg)  # above the progress bar
        elif echo is not None:
            echo(msg)

    ds = run.dataset
    log(f"dataset: {ds.name} ({run.kind}, {ds.path})")
    log(f"imu noise: {run.imu_source}: gyro {run.imu_params.gyro_noise_density:.4g}, accel "
        f"{run.imu_params.accel_noise_density:.4g}, gyro walk {run.imu_params.gyro_random_walk:.4g}, accel walk "
        f"{run.imu_params.accel_random_walk:.4g}, g = {run.imu_params.gravity:g}")
    for w in load_warnings:
        log(f"warning: {w}")
    spans = span_mismatch(ds)
    if spans:
        log(f"warning: {spans}")
    pipe = Pipeline(ds.imu, ds.calibration, run.imu_params, cfg, log)
    source_name, source = frame_source(run, cfg, pipe.bias_gyro, pipe.camera_pose)
    log(f"input: {source_name}" + (" through the front-end" if source_name == "images" else
                                   f" (keyframe every {cfg.input.keyframe_every} frame(s))"))
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=num_frames(run, source_name), unit="frame", desc="previo run", leave=False)

    def tick(fr, rtf):
        bar.update(1)
        bar.set_postfix_str(f"{rtf:.1f}x real time", refresh=False)

    try:
        result = pipe.run(source, tick if bar is not None else None)
    finally:
        if bar is not None:
            bar.close()
            bar = None
    if source_name == "tracks" and ds.tracks is not None:
        try:
            check_time_offset(ds.imu, ds.tracks, result, log)
        except DatasetError as e:  # a bad row in the streamed tracks' first minute (the run stopped there too)
            log(f"time offset check: skipped: {e}")
    if not result.frames and result.stopped is None:
        result.stopped = _no_pose_cause(result, run, cfg)
    smoothed = smoothed_states(result, pipe.imu, run.imu_params)
    if spans:
        result.events.insert(0, {"t_ns": int(ds.imu.t_ns[0]), "kind": "stream_spans", "message": spans})
    if result.stopped:
        log(f"stopped: {result.stopped}; the estimates so far are written")
    info = {"dataset": os.fspath(ds.path or ds.name), "kind": run.kind, "input": source_name,
            "imu_noise": run.imu_source, "groundtruth": os.path.abspath(run.groundtruth) if run.groundtruth else None,
            "warnings": load_warnings}
    with progress_bars(progress):
        summary = write_run(out_dir, result, smoothed, cfg, info, lines)
    return result, summary


def _no_pose_cause(result: RunResult, run: RunInput, cfg: PipelineConfig) -> str:
    """Why a run that ended by itself posed no frame (run.json `stopped`)."""
    n = result.counts["processed"]
    if n:
        return f"no frame posed: the estimator did not initialize in {n} frames (log.txt has the attempts)"
    ds = run.dataset
    t: Any = ds.frames.t_ns if ds.frames is not None else ds.tracks.frame_t_ns if ds.tracks is not None else []
    span = f"spans {(t[-1] - t[0]) * 1e-9:.3f} s" if len(t) else "has no frames"
    return (f"no frame to process: input.start_s = {cfg.input.start_s:g} s, input.end_s = {cfg.input.end_s:g} s; "
            f"the camera stream {span}")
