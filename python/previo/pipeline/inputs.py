"""Opening what `previo run DATASET` is given: an EuRoC ASL folder, a ROS 1 / ROS 2 bag or an EqVIO-style
feature-track file; choosing the IMU noise (--imu-yaml, else the dataset's own imu0/sensor.yaml, else the
EuRoC ADIS16448 defaults) and the ground truth for the evaluation; and the frame source."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from previo import ImuParams
from previo.datasets import (
    Calibration,
    Dataset,
    load_euroc,
    load_rosbag,
    load_track_file,
)
from previo.datasets.calibration import (
    read_camchain_yaml,
    read_camera_yaml,
    read_imu_yaml,
    read_yaml,
)
from previo.datasets.errors import DatasetError
from previo.pipeline.config import PipelineConfig
from previo.pipeline.sources import image_source, track_source

# EuRoC imu0/sensor.yaml (ADIS16448), the same numbers as previo.sim.scenarios.EUROC_IMU.
EUROC_ADIS16448 = {"gyro_noise_density": 1.6968e-04, "accel_noise_density": 2.0e-3, "gyro_random_walk": 1.9393e-05,
                   "accel_random_walk": 3.0e-3}


@dataclass
class RunInput:
    dataset: Dataset
    kind: str  # "euroc", "rosbag", "tracks"
    imu_params: ImuParams
    imu_source: str  # where the IMU noise came from (logged)
    groundtruth: str | None  # path of a reference trajectory file, or None
    warnings: list = field(default_factory=list)  # the readers' repairs while opening (logged, in run.json)


def _is_track_file(path: str) -> bool:
    with open(path, encoding="utf-8", errors="replace") as f:
        return f.readline().startswith("row_type")


def open_dataset(path, imu_yaml=None, calib=None, groundtruth=None) -> RunInput:
    """The dataset at `path` with its IMU noise and ground truth. calib: a camera sensor.yaml or Kalibr
    camchain.yaml (required for bags, which carry no calibration; overrides a folder's own)."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"dataset {path} not found")
    gt = None
    if os.path.isdir(path) and not os.path.exists(os.path.join(path, "metadata.yaml")):
        ds, kind = load_euroc(path, streaming=True), "euroc"  # tracks read as the run uses them
        cand = os.path.join(ds.path or path, "mav0", "state_groundtruth_estimate0", "data.csv")
        if not os.path.exists(cand):
            cand = os.path.join(path, "state_groundtruth_estimate0", "data.csv")
        gt = cand if os.path.exists(cand) else None
    elif os.path.isfile(path) and _is_track_file(path):
        ds, kind = load_track_file(path), "tracks"
    elif path.endswith(".bag") or os.path.isdir(path):
        ds, kind = load_rosbag(path), "rosbag"
    else:
        raise DatasetError(path, "not an EuRoC folder, a ROS bag (.bag or a ROS 2 folder) or a track file "
                           "(first line 'row_type,...')")
    if calib is not None:
        data = read_yaml(calib)
        cam, T_BC = read_camchain_yaml(calib) if "cam0" in data else read_camera_yaml(calib)[:2]
        ds.calibration = Calibration(cam, T_BC, None, ds.calibration.imu if ds.calibration else None)
    if ds.calibration is None:
        raise DatasetError(path, f"no camera calibration in this {kind} dataset: give --calib cam0/sensor.yaml")
    if imu_yaml is not None:
        params, source = read_imu_yaml(imu_yaml)[0], f"--imu-yaml {os.fspath(imu_yaml)}"
    elif ds.calibration.imu is not None:
        params, source = ds.calibration.imu, "the dataset's imu0/sensor.yaml"
    else:
        params, source = ImuParams(**EUROC_ADIS16448), "EuRoC ADIS16448 defaults (no IMU noise in the dataset)"
    if groundtruth is not None:
        if not os.path.exists(groundtruth):
            raise FileNotFoundError(f"ground truth {groundtruth} not found")
        gt = os.fspath(groundtruth)
    return RunInput(ds, kind, params, source, gt)


def frame_source(run: RunInput, config: PipelineConfig, bias_gyro, camera_pose=None):
    """(source name, iterator of FrameInput) for the dataset and config.input.source; camera_pose(t_ns):
    the pipeline's pose for the front-end's re-observation (Pipeline.camera_pose)."""
    ds, inp = run.dataset, config.input
    has_images = ds.frames is not None and ds.frames.has_images
    want = inp.source
    if want == "auto":
        want = "images" if has_images else "tracks"
    if want == "images":
        if not has_images:
            raise ValueError(f"dataset {ds.name}: input.source is 'images' but it has no camera images")
        return "images", image_source(ds.frames, ds.calibration, ds.imu, config.frontend, bias_gyro, inp.start_s,
                                      inp.end_s, inp.prefetch, camera_pose)
    if ds.tracks is None:
        raise ValueError(f"dataset {ds.name}: no camera images and no feature tracks to run on")
    return "tracks", track_source(ds.tracks, inp.keyframe_every, inp.start_s, inp.end_s)


def num_frames(run: RunInput, source: str) -> int:
    ds = run.dataset
    if source == "images":
        return len(ds.frames) if ds.frames is not None else 0
    return ds.tracks.num_frames if ds.tracks is not None else 0
