"""`previo info DATASET`: streams, rates, durations, gaps and calibration of a dataset: a EuRoC ASL folder,
a ROS 1 / ROS 2 bag, an EqVIO track file, or a single EuRoC imu0 / ground-truth csv or TUM trajectory."""

from __future__ import annotations

import argparse
import os

import numpy as np

from previo.datasets import (
    Dataset,
    ImuData,
    load_euroc,
    load_rosbag,
    load_track_file,
    read_euroc_groundtruth,
    read_euroc_imu,
    read_tum,
)
from previo.datasets.coverage import span_mismatch


def _empty_imu() -> ImuData:
    return ImuData(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)))


def _load_csv(path: str) -> Dataset:
    with open(path, encoding="utf-8") as f:
        first = f.readline()
        second = f.readline()
    name = os.path.splitext(os.path.basename(path))[0]
    if first.startswith("row_type"):
        return load_track_file(path)
    ncol = (second or first).count(",") + 1
    if ncol == 7:
        return Dataset(name, read_euroc_imu(path), path=path)
    return Dataset(name, _empty_imu(), ground_truth=read_euroc_groundtruth(path), path=path)


def load_any(path: str) -> Dataset:
    """Dataset from a path: folder -> EuRoC (or a ROS 2 bag folder with metadata.yaml), .bag -> ROS 1 bag,
    .csv -> EqVIO track file, EuRoC imu0 (7 columns) or ground truth csv, .txt -> TUM trajectory."""
    if os.path.isdir(path):
        if os.path.exists(os.path.join(path, "metadata.yaml")):
            return load_rosbag(path)
        return load_euroc(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file or folder")
    if path.endswith(".bag"):
        return load_rosbag(path)
    if path.endswith(".csv"):
        return _load_csv(path)
    if path.endswith(".txt"):
        name = os.path.splitext(os.path.basename(path))[0]
        return Dataset(name, _empty_imu(), ground_truth=read_tum(path), path=path)
    raise ValueError(f"{path}: unknown dataset kind (expected a EuRoC folder, a .bag, a .csv or a TUM .txt)")


def run(args: argparse.Namespace) -> int:
    ds = load_any(args.dataset)
    print(ds.summary())
    warning = span_mismatch(ds)
    if warning:
        print(f"warning: {warning}")
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dataset", help="EuRoC ASL folder, ROS bag (.bag or ROS 2 folder), EqVIO track file, "
                                   "imu0 / ground-truth .csv or TUM .txt")
    p.set_defaults(func=run)
