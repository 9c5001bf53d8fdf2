"""EuRoC ASL folders (`load_euroc`, `write_euroc`): the one on-disk layout of real and simulated data.

    <root>/mav0/imu0/data.csv, sensor.yaml            IMU stream and noise densities
    <root>/mav0/cam0/data.csv, sensor.yaml, data/     frame list, camera calibration, images (PNG)
    <root>/mav0/state_groundtruth_estimate0/data.csv  ground truth (p, q, v, biases)
    <root>/mav0/body.yaml
    <root>/mav0/tracks0/data.csv, landmarks.csv       previo extension: feature tracks (and their truth)

A cam0 without a data/ folder is a frame list without images (what the simulator writes); a data/ folder
that lacks a listed image is an error naming the data.csv line (or, with missing_images="drop", a warning
and the frame is dropped).
"""

from __future__ import annotations

import os
import warnings

import numpy as np

from previo.datasets.calibration import (
    Calibration,
    read_camera_yaml,
    read_imu_yaml,
    write_camera_yaml,
    write_imu_yaml,
)
from previo.datasets.csvio import progress_bar, read_text
from previo.datasets.dataset import Dataset
from previo.datasets.errors import DatasetError, DatasetWarning
from previo.datasets.frames import Frames
from previo.datasets.imu import read_euroc_imu, write_euroc_imu
from previo.datasets.tracks import (
    Tracks,
    TrackStream,
    read_landmarks,
    read_tracks,
    write_landmarks,
    write_tracks,
)
from previo.datasets.trajectory import read_euroc_groundtruth, write_euroc_groundtruth


def _mav0(path) -> str:
    path = os.fspath(path)
    if not os.path.isdir(path):
        raise DatasetError(path, "dataset folder not found")
    if os.path.isdir(os.path.join(path, "mav0")):
        return os.path.join(path, "mav0")
    if os.path.isdir(os.path.join(path, "imu0")):
        return path
    raise DatasetError(path, "not a EuRoC ASL folder: neither mav0/ nor imu0/ inside")


def read_camera_list(path) -> tuple[np.ndarray, list[str], np.ndarray]:
    """cam0/data.csv `t_ns, filename` -> (t_ns, filenames, file line numbers); strictly increasing."""
    text = read_text(path)
    stamps: list[int] = []
    names: list[str] = []
    lines: list[int] = []
    for num, ln in enumerate(text.splitlines(), start=1):
        s = ln.strip()
        if not s or s.startswith("#"):
            continue
        parts = [p.strip() for p in s.split(",")]
        if len(parts) != 2 or not parts[1]:
            raise DatasetError(path, f"expected 2 values (timestamp, filename), found {len(parts)}"
                               + (" (truncated line)" if len(parts) < 2 or not parts[1] else ""),
                               line=num, field="filename" if len(parts) < 2 or not parts[1] else None)
        if not parts[0].isdigit():
            raise DatasetError(path, f"timestamp must be an integer [ns], got '{parts[0]}'", line=num, field="timestamp")
        stamps.append(int(parts[0]))
        names.append(parts[1])
        lines.append(num)
    t = np.array(stamps, dtype=np.int64)
    d = np.diff(t)
    if (d <= 0).any():
        i = int(np.argmax(d <= 0)) + 1
        kind = "duplicate" if d[i - 1] == 0 else "non-monotonic"
        raise DatasetError(path, f"{kind} timestamp {t[i]} (previous {t[i - 1]})", line=lines[i], field="timestamp")
    return t, names, np.array(lines)


def load_euroc(path, missing_images: str = "error", streaming: bool = False) -> Dataset:
    """Reads a EuRoC ASL folder (the sequence folder or its mav0/). Images are loaded lazily. streaming
    (a run on a long recording): the tracks too when cam0/data.csv lists the frames (TrackStream, read
    frame by frame as they are used), and the simulated truth is left unread (ground_truth and landmarks None)."""
    if missing_images not in ("error", "drop"):
        raise ValueError("missing_images must be 'error' or 'drop'")
    mav0 = _mav0(path)
    imu = read_euroc_imu(os.path.join(mav0, "imu0", "data.csv"))
    params, T_BS_imu, imu_rate = None, np.eye(4), None
    imu_yaml = os.path.join(mav0, "imu0", "sensor.yaml")
    if os.path.exists(imu_yaml):
        params, T_BS_imu, imu_rate = read_imu_yaml(imu_yaml)

    frames, calibration = None, None
    cam_dir = os.path.join(mav0, "cam0")
    if os.path.isdir(cam_dir):
        t, names, lines = read_camera_list(os.path.join(cam_dir, "data.csv"))
        img_dir = os.path.join(cam_dir, "data")
        paths = None
        if os.path.isdir(img_dir):
            paths = [os.path.join(img_dir, n) for n in names]
            exists = np.array([os.path.exists(p) for p in paths], bool)
            if not exists.all():
                i = int(np.argmin(exists))
                if missing_images == "error":
                    raise DatasetError(os.path.join(cam_dir, "data.csv"),
                                       f"image {paths[i]} not found ({int((~exists).sum())} missing)",
                                       line=int(lines[i]), field="filename")
                warnings.warn(f"{cam_dir}/data.csv: dropped {int((~exists).sum())} frame(s) whose image is "
                              f"missing, first {paths[i]} (line {lines[i]})", DatasetWarning, stacklevel=2)
                t = t[exists]
                paths = [p for p, e in zip(paths, exists) if e]
        frames = Frames(t, paths)
        cam_yaml = os.path.join(cam_dir, "sensor.yaml")
        if os.path.exists(cam_yaml):
            cam, T_BS_cam, cam_rate = read_camera_yaml(cam_yaml)
            # both T_BS are sensor poses in the body frame; T_BC is the camera in the IMU frame
            T_BC = np.linalg.inv(T_BS_imu) @ T_BS_cam
            calibration = Calibration(cam, T_BC, cam_rate, params, imu_rate)

    gt = None
    gt_csv = os.path.join(mav0, "state_groundtruth_estimate0", "data.csv")
    if os.path.exists(gt_csv) and not streaming:
        gt = read_euroc_groundtruth(gt_csv)

    tracks: Tracks | TrackStream | None = None
    landmarks = None
    tr_csv = os.path.join(mav0, "tracks0", "data.csv")
    if os.path.exists(tr_csv):
        if streaming and frames is not None:
            tracks = TrackStream(tr_csv, frames.t_ns)
        else:
            tracks = read_tracks(tr_csv, frames.t_ns if frames is not None else None)
        lm_csv = os.path.join(mav0, "tracks0", "landmarks.csv")
        if os.path.exists(lm_csv) and not streaming:
            landmarks = read_landmarks(lm_csv)
    root = os.path.dirname(mav0) if os.path.basename(mav0) == "mav0" else mav0
    return Dataset(os.path.basename(os.path.abspath(root)), imu, calibration, frames, tracks, gt, landmarks, path=root)


def write_euroc(dataset: Dataset, out, progress: bool = False) -> str:
    """Writes dataset in the EuRoC ASL layout under out/mav0 (images are not written; frames become the
    cam0/data.csv list). Returns the mav0 path. Floats are written so that load_euroc reads them back exactly."""
    mav0 = os.path.join(os.fspath(out), "mav0")
    os.makedirs(mav0, exist_ok=True)
    bar = progress_bar(total=4, desc="writing", unit="stream", disable=not progress, leave=False)
    with open(os.path.join(mav0, "body.yaml"), "w", encoding="utf-8") as f:
        f.write("%YAML:1.0\ncomment: previo body frame = IMU frame (imu0 T_BS = identity)\n")
    cal = dataset.calibration
    write_euroc_imu(os.path.join(mav0, "imu0", "data.csv"), dataset.imu)
    if cal is not None and cal.imu is not None:
        write_imu_yaml(os.path.join(mav0, "imu0", "sensor.yaml"), cal.imu, cal.imu_rate_hz)
    bar.update()
    if dataset.frames is not None:
        cam_dir = os.path.join(mav0, "cam0")
        os.makedirs(cam_dir, exist_ok=True)
        with open(os.path.join(cam_dir, "data.csv"), "w", encoding="utf-8") as f:
            f.write("#timestamp [ns],filename\n")
            f.writelines(f"{t},{t}.png\n" for t in dataset.frames.t_ns.tolist())
        if cal is not None:
            write_camera_yaml(os.path.join(cam_dir, "sensor.yaml"), cal.camera, cal.T_BC, cal.camera_rate_hz)
    if dataset.ground_truth is not None:
        gdir = os.path.join(mav0, "state_groundtruth_estimate0")
        write_euroc_groundtruth(os.path.join(gdir, "data.csv"), dataset.ground_truth)
        with open(os.path.join(gdir, "sensor.yaml"), "w", encoding="utf-8") as f:
            f.write("%YAML:1.0\nsensor_type: visual-inertial\ncomment: previo simulated truth (body = IMU frame)\n"
                    "T_BS:\n  cols: 4\n  rows: 4\n  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, "
                    "0.0, 0.0, 0.0, 1.0]\n")
    bar.update(2)
    if isinstance(dataset.tracks, TrackStream):
        raise TypeError(f"write_euroc: the tracks of {dataset.name} are streamed from {dataset.tracks.path} "
                         "(load_euroc(..., streaming=True)), not in memory: load it without streaming")
    if dataset.tracks is not None:
        write_tracks(os.path.join(mav0, "tracks0", "data.csv"), dataset.tracks)
        if dataset.landmarks is not None:
            write_landmarks(os.path.join(mav0, "tracks0", "landmarks.csv"), dataset.landmarks)
    bar.update()
    bar.close()
    return mav0
