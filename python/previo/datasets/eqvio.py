"""The EqVIO processed track file (../shared/data/eqvio; gtsam's eqvio_processed_30s.csv): `load_track_file`.

Columns `row_type,t_abs,t_rel,seq,frame_idx,landmark_id,gx,gy,gz,ax,ay,az,bgx,...,u_norm,v_norm,key,value`:
`meta` rows hold key/value pairs (camera_fx.., T_ci_t*, T_ci_q* = the camera pose in the IMU frame, as
cam0 T_BS, quaternion w x y z); `imu` rows gyro then accelerometer; `vision_feature` rows frame_idx,
landmark_id and normalized undistorted u_norm, v_norm. Times t_abs are decimal seconds, converted to int ns
from the text (the file keeps 17 significant digits, so stamps differ from EuRoC's by up to ~1 us).
"""

from __future__ import annotations

import csv
import os

import numpy as np

from previo.datasets.calibration import Calibration
from previo.datasets.camera import CameraModel
from previo.datasets.csvio import not_text, open_text
from previo.datasets.dataset import Dataset
from previo.datasets.errors import DatasetError, short_repr
from previo.datasets.imu import ImuData, check_imu
from previo.datasets.tracks import Tracks
from previo.datasets.trajectory import _seconds_to_ns
from previo.geometry.rotations import quat_to_rot

_IMU_COLS = ["gx", "gy", "gz", "ax", "ay", "az"]


def load_track_file(path) -> Dataset:
    """IMU, tracks (normalized coordinates only) and calibration (intrinsics, T_BC; no distortion, since
    the coordinates are undistorted; resolution unknown; no IMU noise) of an EqVIO track file."""
    try:  # decoding errors surface while iterating
        with open_text(path, newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if not header or header[0] != "row_type":
                raise DatasetError(path, "not an EqVIO track file (first line must start with 'row_type')", line=1)
            col = {name: i for i, name in enumerate(header)}
            need = ["t_abs", "frame_idx", "landmark_id", "u_norm", "v_norm", "key", "value"] + _IMU_COLS
            for name in need:
                if name not in col:
                    raise DatasetError(path, "missing column", line=1, field=name)
            meta, imu_t, imu_v, imu_lines, vis = {}, [], [], [], []
            for num, row in enumerate(reader, start=2):
                if not row:
                    continue
                if len(row) != len(header):
                    raise DatasetError(path, f"expected {len(header)} columns, found {len(row)}"
                                       + (" (truncated line)" if len(row) < len(header) else ""), line=num,
                                       field=header[len(row)] if len(row) < len(header) else None)
                kind = row[0]
                try:
                    if kind == "meta":
                        meta[row[col["key"]]] = row[col["value"]]
                    elif kind == "imu":
                        field = "t_abs"
                        imu_t.append(_seconds_to_ns(row[col["t_abs"]]))
                        vals = []
                        for field in _IMU_COLS:
                            vals.append(float(row[col[field]]))
                        imu_v.append(vals)
                        imu_lines.append(num)
                    elif kind == "vision_feature":
                        field = "t_abs"
                        t = _seconds_to_ns(row[col["t_abs"]])
                        vals = []
                        for field in ("frame_idx", "landmark_id"):
                            vals.append(int(row[col[field]]))
                            if not 0 <= vals[-1] < 2**63:
                                raise OverflowError("not an index in [0, 2^63)")
                        for field in ("u_norm", "v_norm"):
                            vals.append(float(row[col[field]]))
                        vis.append((t, *vals, num))
                    else:
                        raise DatasetError(path, f"unknown row type {short_repr(kind)}", line=num, field="row_type")
                except ValueError as e:
                    if isinstance(e, DatasetError):
                        raise
                    raise DatasetError(path, f"not a number: '{short_repr(row[col[field]])[1:-1]}'", line=num,
                                       field=field) from None
                except OverflowError as e:
                    raise DatasetError(path, f"'{short_repr(row[col[field]])[1:-1]}' is {e}", line=num, field=field) from None
    except UnicodeDecodeError:
        raise not_text(path, reader.line_num + 1) from None
    except csv.Error as e:  # e.g. a NUL byte
        raise DatasetError(path, f"not a CSV line: {e}", line=reader.line_num) from None
    imu_arr = np.array(imu_v).reshape(-1, 6)
    bad = ~np.isfinite(imu_arr)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise DatasetError(path, "value is not finite", line=imu_lines[i], field=_IMU_COLS[j])
    imu = check_imu(ImuData(np.array(imu_t, np.int64), imu_arr[:, :3], imu_arr[:, 3:]), path, imu_lines)
    tracks = _tracks(path, vis)
    calibration = _calibration(path, meta)
    if tracks.num_frames > 1:  # the file has no camera rate: take the frames'
        calibration.camera_rate_hz = float(1e9 / np.median(np.diff(tracks.frame_t_ns)))
    return Dataset(os.path.splitext(os.path.basename(os.fspath(path)))[0], imu, calibration,
                   None, tracks, None, None, meta, os.fspath(path))


def _tracks(path, vis) -> Tracks:
    if not vis:
        return Tracks(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 2)))
    t = np.array([v[0] for v in vis], np.int64)
    frame = np.array([v[1] for v in vis], np.int64)
    ids = np.array([v[2] for v in vis], np.int64)
    xn = np.array([(v[3], v[4]) for v in vis])
    lines = [v[5] for v in vis]
    bad = ~np.isfinite(xn)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise DatasetError(path, "value is not finite", line=lines[i], field=("u_norm", "v_norm")[j])
    if frame.min() < 0:
        i = int(np.argmin(frame))
        raise DatasetError(path, "negative frame index", line=lines[i], field="frame_idx")
    # Frames 0..n-1, each with rows: checked on the distinct indices, never allocating by an index's value
    # (a frame_idx of 2e8 is one row, not 2e8 frames).
    present, first, inverse = np.unique(frame, return_index=True, return_inverse=True)
    gap = np.flatnonzero(present != np.arange(len(present)))
    if gap.size:
        k = int(gap[0])
        raise DatasetError(path, f"frames {k}..{int(present[k]) - 1} have no feature rows", field="frame_idx")
    frame_t = t[first]
    mism = frame_t[inverse] != t
    if mism.any():
        i = int(np.argmax(mism))
        raise DatasetError(path, f"frame {frame[i]} has two timestamps", line=lines[i], field="t_abs")
    d = np.diff(frame_t)
    if (d <= 0).any():
        k = int(np.argmax(d <= 0)) + 1
        raise DatasetError(path, f"frame {k} is not after frame {k - 1} in time", line=lines[int(np.argmax(frame == k))],
                           field="t_abs")
    return Tracks(frame_t, frame, ids, xn)


def _calibration(path, meta: dict) -> Calibration:
    keys = ["camera_fx", "camera_fy", "camera_cx", "camera_cy"]
    tkeys = ["T_ci_tx", "T_ci_ty", "T_ci_tz", "T_ci_qw", "T_ci_qx", "T_ci_qy", "T_ci_qz"]
    if not all(k in meta for k in keys + tkeys):
        missing = [k for k in keys + tkeys if k not in meta]
        raise DatasetError(path, "missing meta rows for the calibration", field=",".join(missing))
    vals = {}
    for k in keys + tkeys:
        try:
            vals[k] = float(meta[k])
        except ValueError:
            raise DatasetError(path, f"meta value is not a number: '{meta[k]}'", field=k) from None
        if not np.isfinite(vals[k]):
            raise DatasetError(path, f"meta value is not finite: '{meta[k]}'", field=k)
    q = np.array([vals[k] for k in tkeys[3:]])
    if abs(np.linalg.norm(q) - 1) > 1e-3:  # a zero or garbled quaternion would make NaN extrinsics
        raise DatasetError(path, f"quaternion (w, x, y, z) = {q.tolist()} has norm {np.linalg.norm(q):.6g}, not 1",
                           field="T_ci_qw..T_ci_qz")
    T = np.eye(4)
    T[:3, :3] = quat_to_rot(q / np.linalg.norm(q))
    T[:3, 3] = [vals[k] for k in tkeys[:3]]
    try:
        cam = CameraModel(tuple(vals[k] for k in keys))
    except ValueError as e:
        raise DatasetError(path, str(e), field="camera_fx..camera_cy") from None
    return Calibration(cam, T, None, None, None)
