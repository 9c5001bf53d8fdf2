"""Datasets: one in-memory form for real and simulated recordings (docs/datasets.md).

ImuData, Calibration, CameraModel, Trajectory, Tracks, Frames, Landmarks, Dataset; readers and writers for
EuRoC ASL folders, EuRoC ground truth, TUM trajectories, the EqVIO track file, Kalibr sensor.yaml, ROS bags.
"""

from previo.datasets.calibration import (
                                         Calibration,
                                         read_camchain_yaml,
                                         read_camera_yaml,
                                         read_imu_yaml,
                                         read_yaml,
)
from previo.datasets.camera import CameraModel
from previo.datasets.dataset import Dataset
from previo.datasets.eqvio import load_track_file
from previo.datasets.errors import DatasetError, DatasetWarning
from previo.datasets.euroc import load_euroc, write_euroc
from previo.datasets.frames import Frames
from previo.datasets.imu import ImuData, read_euroc_imu, write_euroc_imu
from previo.datasets.png import read_image
from previo.datasets.rosbag import load_rosbag, write_rosbag
from previo.datasets.tracks import (
                                         FrameObservations,
                                         Landmarks,
                                         Tracks,
                                         TrackStream,
                                         read_tracks,
                                         write_tracks,
)
from previo.datasets.trajectory import (
                                         Trajectory,
                                         read_euroc_groundtruth,
                                         read_tum,
                                         write_euroc_groundtruth,
                                         write_tum,
)

__all__ = [
                                         "Calibration",
                                         "CameraModel",
                                         "Dataset",
                                         "DatasetError",
                                         "DatasetWarning",
                                         "FrameObservations",
                                         "Frames",
                                         "ImuData",
                                         "Landmarks",
                                         "TrackStream",
                                         "Tracks",
                                         "Trajectory",
                                         "load_euroc",
                                         "load_rosbag",
                                         "load_track_file",
                                         "read_camchain_yaml",
                                         "read_camera_yaml",
                                         "read_euroc_groundtruth",
                                         "read_euroc_imu",
                                         "read_image",
                                         "read_imu_yaml",
                                         "read_tracks",
                                         "read_tum",
                                         "read_yaml",
                                         "write_euroc",
                                         "write_euroc_groundtruth",
                                         "write_euroc_imu",
                                         "write_rosbag",
                                         "write_tracks",
                                         "write_tum",
]
