"""`run_dataset`: one `previo run` from a dataset path to a written run directory (docs/pipeline.md)."""

from __future__ import annotations

import os

from previo.pipeline.config import PipelineConfig, load_config
from previo.pipeline.inputs import RunInput, frame_source, num_frames, open_dataset
from previo.pipeline.output import write_run
from previo.pipeline.runner import Pipeline, RunResult, smoothed_states


def run_dataset(dataset, out_dir, config: PipelineConfig | str | None = None, imu_yaml=None, calib=None,
                groundtruth=None, progress: bool = False, echo=None) -> tuple[RunResult, dict]:
    """Runs the pipeline on `dataset` (a path, or an already opened RunInput) and writes out_dir.
    echo(line): also receives every log line (the command prints them). Returns (result, run.json dict)."""
    cfg = config if isinstance(config, PipelineConfig) else load_config(config)
    run = dataset if isinstance(dataset, RunInput) else open_dataset(dataset, imu_yaml, calib, groundtruth)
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
    smoothed = smoothed_states(result, pipe.imu, run.imu_params)
    if result.stopped:
        log(f"stopped: {result.stopped}; the estimates so far are written")
    info = {"dataset": os.fspath(ds.path or ds.name), "kind": run.kind, "input": source_name,
            "imu_noise": run.imu_source, "groundtruth": os.path.abspath(run.groundtruth) if run.groundtruth else None}
    summary = write_run(out_dir, result, smoothed, cfg, info, lines)
    return result, summary
