"""Sensor calibration in memory (`Calibration`) and the Kalibr / EuRoC sensor.yaml reader and writer.

EuRoC files start with the OpenCV header `%YAML:1.0`, which PyYAML rejects as a directive of an unknown
version; it is dropped before parsing. Every missing or malformed field is reported with the file name.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass

import numpy as np
import yaml

from previo import ImuParams
from previo.datasets.camera import (
    EUROC_CAM0,
    EUROC_CAMERA_RATE_HZ,
    EUROC_T_BC,
    CameraModel,
    distortion_model_name,
)
from previo.datasets.csvio import read_text
from previo.datasets.errors import DatasetError, short_repr


@dataclass
class Calibration:
    """camera: CameraModel (model name, intrinsics, distortion model and coefficients, resolution);
    T_BC: 4x4 camera pose in the body (IMU) frame; camera_rate_hz; imu: ImuParams or None;
    imu_rate_hz (None when unknown)."""

    camera: CameraModel
    T_BC: np.ndarray
    camera_rate_hz: float | None = None
    imu: ImuParams | None = None
    imu_rate_hz: float | None = None

    def __post_init__(self):
        self.T_BC = np.asarray(self.T_BC, dtype=float)
        if self.T_BC.shape != (4, 4):
            raise ValueError(f"T_BC must be 4x4, got {self.T_BC.shape}")

    @property
    def R_BC(self) -> np.ndarray:
        return self.T_BC[:3, :3]

    @property
    def t_BC(self) -> np.ndarray:
        return self.T_BC[:3, 3]

    @classmethod
    def euroc_default(cls, imu: ImuParams | None = None) -> Calibration:
        """EuRoC cam0 intrinsics, distortion, resolution, rate and T_BC (cam0/sensor.yaml), IMU at 200 Hz."""
        return cls(copy.deepcopy(EUROC_CAM0), EUROC_T_BC.copy(), EUROC_CAMERA_RATE_HZ, imu, 200.0)

    def summary(self) -> str:
        c = self.camera
        res = f"{c.resolution[0]}x{c.resolution[1]}" if c.resolution else "unknown"
        lines = [
            (f"camera: {c.model}, intrinsics fx fy cx cy = {', '.join(f'{x:g}' for x in c.intrinsics)}, "
            f"distortion {c.distortion_model} [{', '.join(f'{x:g}' for x in c.distortion)}], resolution {res}"),
            f"camera rate: {self.camera_rate_hz:g} Hz" if self.camera_rate_hz else "camera rate: unknown",
            "T_BC: t = [" + ", ".join(f"{x:.4f}" for x in self.t_BC) + "] m, R rows = "
            + "; ".join(" ".join(f"{x:.4f}" for x in row) for row in self.R_BC),
        ]
        if self.imu is not None:
            p = self.imu
            lines.append(f"imu noise: gyro {p.gyro_noise_density:.4g} rad/s/sqrt(Hz), accel {p.accel_noise_density:.4g} "
                         f"m/s^2/sqrt(Hz), gyro walk {p.gyro_random_walk:.4g} rad/s^2/sqrt(Hz), accel walk "
                         f"{p.accel_random_walk:.4g} m/s^3/sqrt(Hz), g = {p.gravity:g}")
        else:
            lines.append("imu noise: unknown")
        return "\n".join(lines)


def read_yaml(path) -> dict:
    """A sensor.yaml as a dict (the `%YAML:1.0` line of OpenCV/EuRoC files is dropped)."""
    text = read_text(path)
    offset = 0
    if text.startswith("%YAML"):
        text = text.split("\n", 1)[1] if "\n" in text else ""
        offset = 1
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = mark.line + 1 + offset if mark is not None else None
        raise DatasetError(path, f"invalid YAML: {getattr(e, 'problem', e)}", line=line) from None
    if not isinstance(data, dict):
        raise DatasetError(path, "expected a YAML mapping of sensor fields")
    return data


def _field(data: dict, path, name: str, n: int | None = None):
    if name not in data:
        raise DatasetError(path, "missing", field=name)
    val = data[name]
    if n is not None:
        if not isinstance(val, (list, tuple)) or len(val) != n:
            raise DatasetError(path, f"expected a list of {n} numbers, got {short_repr(val)}", field=name)
        try:
            val = [float(x) for x in val]
        except (TypeError, ValueError):
            raise DatasetError(path, f"expected numbers, got {short_repr(val)}", field=name) from None
        if not np.all(np.isfinite(val)):
            raise DatasetError(path, f"non-finite value in {short_repr(val)}", field=name)
    return val


def _matrix(data: dict, path, name: str) -> np.ndarray:
    m = _field(data, path, name)
    if not isinstance(m, dict) or "data" not in m:
        raise DatasetError(path, "expected a mapping with rows, cols, data", field=name)
    shape = (m.get("rows", 4), m.get("cols", 4))
    if shape != (4, 4):
        raise DatasetError(path, f"expected a 4x4 transform, got rows, cols = {short_repr(shape)}", field=name)
    T = np.array(_field(m, path, "data", 16)).reshape(4, 4)
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0 or not np.allclose(T[3], [0, 0, 0, 1]):
        raise DatasetError(path, "not a rigid transform (rotation block not orthonormal or last row not 0 0 0 1)",
                           field=name)
    return T


def _rate(data: dict, path, name: str = "rate_hz") -> float | None:
    """An optional sensor rate [Hz]: a finite positive number."""
    v = data.get(name)
    if v is None:
        return None
    try:
        rate = float(v)
    except (TypeError, ValueError):
        rate = float("nan")
    if isinstance(v, bool) or not (np.isfinite(rate) and rate > 0):
        raise DatasetError(path, f"expected a positive rate in Hz, got {short_repr(v)}", field=name)
    return rate


def read_camera_yaml(path) -> tuple[CameraModel, np.ndarray, float | None]:
    """(CameraModel, T_BS 4x4, rate_hz) of a Kalibr/EuRoC camera sensor.yaml (resolution optional: None)."""
    d = read_yaml(path)
    model = _field(d, path, "camera_model")
    dist_model = d.get("distortion_model", "none")
    coeffs = d.get("distortion_coefficients", [])
    try:
        cam = CameraModel(
            intrinsics=_field(d, path, "intrinsics", 4),
            distortion_model=dist_model,
            distortion=tuple(_field(d, path, "distortion_coefficients", len(coeffs))) if coeffs else (),
            resolution=tuple(_field(d, path, "resolution", 2)) if "resolution" in d else None,
            model=model,
        )
    except ValueError as e:
        if isinstance(e, DatasetError):
            raise
        raise DatasetError(path, str(e), field="camera_model/distortion_model") from None
    return cam, _matrix(d, path, "T_BS"), _rate(d, path)


def read_camchain_yaml(path, camera: str = "cam0") -> tuple[CameraModel, np.ndarray]:
    """(CameraModel, T_BC) of one camera of a Kalibr camchain.yaml: `camera_model`, `intrinsics`,
    `distortion_model` (radtan / equidistant), `distortion_coeffs`, `resolution` and `T_cam_imu` (maps IMU
    points into the camera, so T_BC = T_cam_imu^-1)."""
    d = read_yaml(path)
    if camera not in d or not isinstance(d[camera], dict):
        raise DatasetError(path, f"no camera '{camera}' (found: {', '.join(map(str, d))})", field=camera)
    c = d[camera]
    rows = _field(c, path, "T_cam_imu")
    try:
        T = np.array(rows, dtype=float)
    except (TypeError, ValueError):
        T = np.zeros(0)
    if T.shape != (4, 4):
        raise DatasetError(path, f"expected 4 rows of 4 numbers, got {short_repr(rows)}", field=f"{camera}.T_cam_imu")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise DatasetError(path, "not a rigid transform", field=f"{camera}.T_cam_imu")
    dist = _field(c, path, "distortion_model")
    try:
        dist = distortion_model_name(dist)
    except ValueError as e:
        raise DatasetError(path, str(e), field=f"{camera}.distortion_model") from None
    coeffs = c.get("distortion_coeffs", [])
    try:
        cam = CameraModel(_field(c, path, "intrinsics", 4), dist,
                          tuple(_field(c, path, "distortion_coeffs", len(coeffs))) if coeffs else (),
                          tuple(_field(c, path, "resolution", 2)), _field(c, path, "camera_model"))
    except ValueError as e:
        if isinstance(e, DatasetError):
            raise
        raise DatasetError(path, str(e), field=f"{camera}.camera_model/distortion") from None
    return cam, np.linalg.inv(T)


IMU_NOISE_MAX = 100.0  # noise densities and random walks above this are no IMU's (ADIS16448: 1.7e-4 .. 3e-3)


def read_imu_yaml(path, gravity: float = 9.81) -> tuple[ImuParams, np.ndarray, float | None]:
    """(ImuParams, T_BS 4x4, rate_hz) of a EuRoC imu sensor.yaml or a Kalibr imu.yaml (keys under `imu0:`,
    rate as `update_rate`). Numbers may be quoted. The file's `gravity` or `gravity_magnitude` [m/s^2],
    when present, overrides the `gravity` argument. The one reader of IMU noise files: ImuParams.from_yaml
    calls it."""
    d = read_yaml(path)
    top = d
    if "gyroscope_noise_density" not in d and isinstance(d.get("imu0"), dict):
        d = {**{k: v for k, v in top.items() if k in ("gravity", "gravity_magnitude")}, **d["imu0"]}
        if "update_rate" in d:
            d.setdefault("rate_hz", d["update_rate"])
    vals = {}
    for name in ("gyroscope_noise_density", "accelerometer_noise_density", "gyroscope_random_walk",
                 "accelerometer_random_walk"):
        v = _field(d, path, name)
        try:
            if isinstance(v, bool):
                raise TypeError
            v = float(v)  # a number, or a quoted one
        except (TypeError, ValueError):
            raise DatasetError(path, f"expected a number, got {short_repr(v)}", field=name) from None
        if not 0 < v <= IMU_NOISE_MAX:  # zero makes the preintegrated covariance singular
            raise DatasetError(path, f"must be in (0, {IMU_NOISE_MAX:g}] (SI units per sqrt(Hz)), got {short_repr(v)}",
                               field=name)
        vals[name] = v
    for name in ("gravity", "gravity_magnitude"):
        if name in d:
            try:
                gravity = float(d[name])
            except (TypeError, ValueError):
                gravity = float("nan")
            if isinstance(d[name], bool) or not 0 < gravity <= 100:
                raise DatasetError(path, f"expected |g| in (0, 100] m/s^2, got {short_repr(d[name])}", field=name)
    params = ImuParams(vals["gyroscope_noise_density"], vals["accelerometer_noise_density"],
                       vals["gyroscope_random_walk"], vals["accelerometer_random_walk"], gravity)
    T = _matrix(d, path, "T_BS") if "T_BS" in d else np.eye(4)
    return params, T, _rate(d, path)


def _matrix_yaml(T: np.ndarray) -> str:
    rows = [", ".join(repr(float(x)) for x in row) for row in np.asarray(T)]
    return "  cols: 4\n  rows: 4\n  data: [" + ",\n         ".join(rows) + "]\n"


def write_camera_yaml(path, cam: CameraModel, T_BS: np.ndarray, rate_hz: float | None) -> None:
    os.makedirs(os.path.dirname(os.fspath(path)) or ".", exist_ok=True)
    text = ("%YAML:1.0\nsensor_type: camera\ncomment: previo\n\nT_BS:\n" + _matrix_yaml(T_BS)
            + (f"\nrate_hz: {float(rate_hz)!r}\n" if rate_hz is not None else "\n")
            + (f"resolution: [{cam.resolution[0]}, {cam.resolution[1]}]\n" if cam.resolution else "")
            + f"camera_model: {cam.model}\n"
            + "intrinsics: [" + ", ".join(repr(float(x)) for x in cam.intrinsics) + "] #fu, fv, cu, cv\n"
            + f"distortion_model: {cam.distortion_model}\n"
            + "distortion_coefficients: [" + ", ".join(repr(float(x)) for x in cam.distortion) + "]\n")
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)


def write_imu_yaml(path, params: ImuParams, rate_hz: float | None, T_BS: np.ndarray | None = None) -> None:
    os.makedirs(os.path.dirname(os.fspath(path)) or ".", exist_ok=True)
    text = ("%YAML:1.0\nsensor_type: imu\ncomment: previo\n\nT_BS:\n" + _matrix_yaml(np.eye(4) if T_BS is None else T_BS)
            + (f"rate_hz: {float(rate_hz)!r}\n" if rate_hz is not None else "")
            + f"\ngyroscope_noise_density: {float(params.gyro_noise_density)!r}\n"
            + f"gyroscope_random_walk: {float(params.gyro_random_walk)!r}\n"
            + f"accelerometer_noise_density: {float(params.accel_noise_density)!r}\n"
            + f"accelerometer_random_walk: {float(params.accel_random_walk)!r}\n")
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
