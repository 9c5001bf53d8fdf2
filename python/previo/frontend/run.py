"""Running the front-end over a recording: frames (EuRoC folder, ROS bag, rendered dataset) with gyro
hints from the IMU between consecutive frames, into previo.datasets.Tracks (the pipeline's input form)."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

from previo.datasets.tracks import Tracks
from previo.frontend.config import FrontendConfig
from previo.frontend.gyro import body_rotation, camera_rotation
from previo.frontend.tracker import FrameStats, FrameTracks, Frontend


def imu_covers(imu, t0_ns: int, t1_ns: int, max_gap_factor: float = 3.0) -> bool:
    """True when IMU samples span [t0_ns, t1_ns] with no interval longer than max_gap_factor times the
    median sample interval (an IMU gap would otherwise be bridged by holding one sample)."""
    if imu is None or len(imu) < 2 or imu.t_ns[0] > t0_ns or imu.t_ns[-1] < t1_ns:
        return False
    i0 = int(np.searchsorted(imu.t_ns, t0_ns, side="right")) - 1
    i1 = int(np.searchsorted(imu.t_ns, t1_ns, side="left"))
    steps = np.diff(imu.t_ns[i0:i1 + 1])
    return bool(steps.size == 0 or steps.max() <= max_gap_factor * np.median(np.diff(imu.t_ns)))


def track_frames(frames, calibration, imu=None, config: FrontendConfig | None = None, bias_gyro=None,
                 progress: Callable[[int, int], None] | None = None) -> Iterator[FrameTracks]:
    """FrameTracks for every frame of `frames` (previo.datasets.Frames with images). calibration: with
    .camera and .T_BC; imu: previo.datasets.ImuData or None. With an IMU the rotation hint of each frame
    is the gyro rotation since the previous frame (bias_gyro subtracted), mapped to the camera by T_BC;
    where the IMU does not cover the interval, or has a gap in it (imu_covers), the frame gets no hint."""
    if not frames.has_images:
        raise ValueError("the dataset's frames have no images (timestamps only): nothing to track")
    fe = Frontend(calibration, config)
    R_BC = np.asarray(calibration.T_BC, float)[:3, :3]
    n = len(frames)
    for i in range(n):
        hint = None
        if i and imu_covers(imu, int(frames.t_ns[i - 1]), int(frames.t_ns[i])):
            R_B = body_rotation(imu.t_ns, imu.gyro, int(frames.t_ns[i - 1]), int(frames.t_ns[i]), bias_gyro)
            hint = camera_rotation(R_BC, R_B)
        yield fe.process(int(frames.t_ns[i]), frames.image(i), hint)
        if progress is not None:
            progress(i + 1, n)


def to_tracks(frame_t_ns, outputs: list[FrameTracks]) -> Tracks:
    """The outputs as previo.datasets.Tracks (frame index, track id, normalized coordinates, pixels)."""
    frame = np.concatenate([np.full(len(o), i, np.int64) for i, o in enumerate(outputs)] or [np.zeros(0, np.int64)])
    cat = lambda xs, shape: np.concatenate(xs) if xs else np.zeros(shape)
    return Tracks(np.asarray(frame_t_ns, np.int64), frame, cat([o.ids for o in outputs], 0),
                  cat([o.normalized for o in outputs], (0, 2)), cat([o.pixels for o in outputs], (0, 2)))


def track_dataset(dataset, config: FrontendConfig | None = None, bias_gyro=None,
                  progress: Callable[[int, int], None] | None = None) -> tuple[Tracks, list[FrameStats]]:
    """Tracks and per-frame statistics of a previo.datasets.Dataset with images and a calibration."""
    if dataset.frames is None or dataset.calibration is None:
        raise ValueError(f"dataset {dataset.name}: tracking needs camera frames and a camera calibration")
    outputs = list(track_frames(dataset.frames, dataset.calibration, dataset.imu, config, bias_gyro, progress))
    return to_tracks(dataset.frames.t_ns, outputs), [o.stats for o in outputs]
