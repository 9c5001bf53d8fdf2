"""`previo info DATASET`: streams, rates, durations, gaps and calibration of a dataset: a EuRoC ASL folder,
an EqVIO track file (.csv), or a ROS 1 / ROS 2 bag."""

from __future__ import annotations

import argparse
import os

from previo.datasets import load_euroc, load_rosbag, load_track_file


def load_any(path: str):
    """Dataset from a path: folder -> EuRoC (or a ROS 2 bag folder with metadata.yaml), .bag -> ROS 1 bag,
    .csv -> EqVIO track file."""
    if os.path.isdir(path):
        if os.path.exists(os.path.join(path, "metadata.yaml")):
            return load_rosbag(path)
        return load_euroc(path)
    if path.endswith(".bag"):
        return load_rosbag(path)
    if path.endswith(".csv"):
        return load_track_file(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file or folder")
    raise ValueError(f"{path}: unknown dataset kind (expected a EuRoC folder, a .bag or an EqVIO .csv)")


def run(args: argparse.Namespace) -> int:
    print(load_any(args.dataset).summary())
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="summarize a dataset (streams, rates, gaps, calibration)")
    p.add_argument("dataset", help="EuRoC ASL folder, ROS bag (.bag or ROS 2 folder) or EqVIO track file (.csv)")
    p.set_defaults(func=run)
