"""The camera model (Kalibr / EuRoC sensor.yaml conventions): pinhole projection with radial-tangential
(`radial-tangential`, k1 k2 p1 p2) or equidistant (`equidistant`, Kannala-Brandt k1..k4) distortion, or none.
DISTORTION_MODELS is the one table of model names (other names files use: DISTORTION_ALIASES); the
front-end's CameraPoints (previo.frontend.camera_points) is an OpenCV adapter of this model.

Coordinates: a point P_C = (X, Y, Z) in the camera frame (z forward, x right, y down) has normalized
undistorted coordinates x_n = (X/Z, Y/Z); distortion maps x_n to x_d; pixels are u = fx x_d + cx,
v = fy y_d + cy. `undistort` inverts the distortion by Newton's method on the analytic Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from previo.datasets.errors import short_repr

DISTORTION_MODELS = {"none": 0, "radial-tangential": 4, "equidistant": 4}  # name -> number of coefficients
DISTORTION_ALIASES = {"radtan": "radial-tangential", "fisheye": "equidistant"}  # Kalibr's and OpenCV's names


def distortion_model_name(name) -> str:
    """The table's name of a distortion model given by its name or an alias (any case); ValueError otherwise."""
    key = DISTORTION_ALIASES.get(name.lower(), name.lower()) if isinstance(name, str) else None
    if key not in DISTORTION_MODELS:
        raise ValueError(f"distortion_model {short_repr(name)} is not supported "
                         f"({', '.join(DISTORTION_MODELS)}; aliases {', '.join(DISTORTION_ALIASES)})")
    return key


@dataclass
class CameraModel:
    """Pinhole camera with intrinsics (fx, fy, cx, cy), a distortion model and its coefficients, and the
    image resolution (width, height) in pixels (None when unknown, e.g. for normalized-only tracks)."""

    intrinsics: tuple
    distortion_model: str = "none"
    distortion: tuple = field(default_factory=tuple)
    resolution: tuple | None = None
    model: str = "pinhole"

    def __post_init__(self):
        self.intrinsics = tuple(float(x) for x in self.intrinsics)
        if len(self.intrinsics) != 4:
            raise ValueError(f"camera intrinsics must be [fx, fy, cx, cy], got {self.intrinsics}")
        if not (np.isfinite(self.intrinsics).all() and self.intrinsics[0] > 0 and self.intrinsics[1] > 0):
            raise ValueError(f"camera intrinsics [fx, fy, cx, cy] must be finite with fx, fy > 0, got {self.intrinsics}")
        if not isinstance(self.model, str) or self.model != "pinhole":
            raise ValueError(f"camera model {short_repr(self.model)} is not supported (pinhole only)")
        self.distortion_model = distortion_model_name(self.distortion_model)
        if self.distortion_model == "none" and not self.distortion:
            self.distortion = ()
        self.distortion = tuple(float(x) for x in self.distortion)
        n = DISTORTION_MODELS[self.distortion_model]
        if len(self.distortion) != n:
            raise ValueError(f"{self.distortion_model} distortion needs {n} coefficients, got {len(self.distortion)}")
        if not np.isfinite(self.distortion).all():
            raise ValueError(f"distortion coefficients must be finite, got {self.distortion}")
        if self.resolution is not None:
            w, h = self.resolution
            if not all(0 < float(x) <= 100_000 and float(x).is_integer() for x in (w, h)):
                raise ValueError(f"camera resolution must be two positive integers (width, height), got {self.resolution}")
            self.resolution = (int(w), int(h))

    @property
    def K(self) -> np.ndarray:
        fx, fy, cx, cy = self.intrinsics
        return np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])

    # -- distortion on normalized coordinates -----------------------------------------------------------
    def distort(self, xn: np.ndarray) -> np.ndarray:
        return self._distort(np.asarray(xn, dtype=float).reshape(-1, 2))[0]

    def distort_jacobian(self, xn: np.ndarray) -> np.ndarray:
        """d x_d / d x_n, (N, 2, 2)."""
        return self._distort(np.asarray(xn, dtype=float).reshape(-1, 2))[1]

    def _distort(self, xn):
        x, y = xn[:, 0], xn[:, 1]
        n = xn.shape[0]
        if self.distortion_model == "none":
            return xn.copy(), np.broadcast_to(np.eye(2), (n, 2, 2)).copy()
        if self.distortion_model == "radial-tangential":
            k1, k2, p1, p2 = self.distortion
            r2 = x * x + y * y
            rad = 1 + k1 * r2 + k2 * r2 * r2
            drad = k1 + 2 * k2 * r2  # d rad / d r2
            xd = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
            yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
            J = np.empty((n, 2, 2))
            J[:, 0, 0] = rad + 2 * x * x * drad + 2 * p1 * y + 6 * p2 * x
            J[:, 0, 1] = 2 * x * y * drad + 2 * p1 * x + 2 * p2 * y
            J[:, 1, 0] = 2 * x * y * drad + 2 * p1 * x + 2 * p2 * y
            J[:, 1, 1] = rad + 2 * y * y * drad + 6 * p1 * y + 2 * p2 * x
            return np.stack([xd, yd], -1), J
        # equidistant: theta = atan(r), theta_d = theta (1 + k1 th^2 + k2 th^4 + k3 th^6 + k4 th^8), x_d = theta_d / r x
        k1, k2, k3, k4 = self.distortion
        r = np.sqrt(x * x + y * y)
        th = np.arctan(r)
        t2 = th * th
        thd = th * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
        dthd = 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))  # d theta_d / d theta
        small = r < 1e-10
        rs = np.where(small, 1.0, r)
        s = np.where(small, 1.0, thd / rs)  # theta_d / r -> 1 as r -> 0
        # ds/dr = (dthd/dth * dth/dr * r - thd) / r^2, dth/dr = 1 / (1 + r^2)
        ds_dr = np.where(small, 0.0, (dthd / (1 + rs * rs) * rs - thd) / (rs * rs))
        J = np.empty((n, 2, 2))
        ux, uy = np.where(small, 0.0, x / rs), np.where(small, 0.0, y / rs)
        J[:, 0, 0] = s + x * ds_dr * ux
        J[:, 0, 1] = x * ds_dr * uy
        J[:, 1, 0] = y * ds_dr * ux
        J[:, 1, 1] = s + y * ds_dr * uy
        return np.stack([x * s, y * s], -1), J

    def undistort(self, xd: np.ndarray, iterations: int = 20, tol: float = 1e-14, x0=None) -> np.ndarray:
        """Inverse of distort by Newton's method from x0 (default x_n = x_d); (N, 2). Equidistant: a 1-D
        Newton solve for theta, and NaN where theta >= 89.9 deg (a fisheye pixel whose ray has no finite x_n)."""
        xd = np.asarray(xd, dtype=float).reshape(-1, 2)
        if self.distortion_model == "none":
            return xd.copy()
        if self.distortion_model == "equidistant":
            return self._undistort_equidistant(xd, iterations, tol)
        xn = xd.copy() if x0 is None else np.array(x0, dtype=float).reshape(-1, 2)
        for _ in range(iterations):
            f, J = self._distort(xn)
            r = xd - f
            det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
            step = np.stack([J[:, 1, 1] * r[:, 0] - J[:, 0, 1] * r[:, 1],
                             J[:, 0, 0] * r[:, 1] - J[:, 1, 0] * r[:, 0]], -1) / det[:, None]
            xn = xn + step
            if np.max(np.abs(step), initial=0.0) < tol:
                break
        return xn

    def _undistort_equidistant(self, xd, iterations, tol):
        k1, k2, k3, k4 = self.distortion
        thd = np.linalg.norm(xd, axis=1)
        th = thd.copy()
        for _ in range(iterations):
            t2 = th * th
            f = th * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))) - thd
            df = 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))
            step = f / df
            th = th - step
            if np.max(np.abs(step), initial=0.0) < tol:
                break
        ok = (th >= 0) & (th < np.deg2rad(89.9))
        small = thd < 1e-12
        scale = np.where(small, 1.0, np.tan(np.where(ok, th, 0.0)) / np.where(small, 1.0, thd))
        return np.where(ok[:, None], xd * scale[:, None], np.nan)

    # -- pixels -----------------------------------------------------------------------------------------
    def normalized_to_pixel(self, xn: np.ndarray) -> np.ndarray:
        fx, fy, cx, cy = self.intrinsics
        xd = self.distort(xn)
        return np.stack([fx * xd[:, 0] + cx, fy * xd[:, 1] + cy], -1)

    def pixel_to_normalized(self, uv: np.ndarray, x0=None) -> np.ndarray:
        """Normalized undistorted coordinates of pixels; x0: an optional close initial guess (radtan)."""
        fx, fy, cx, cy = self.intrinsics
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        return self.undistort(np.stack([(uv[:, 0] - cx) / fx, (uv[:, 1] - cy) / fy], -1), x0=x0)

    def project(self, P_C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) of camera-frame points (N, 3) and a mask of points with Z > 0."""
        P_C = np.asarray(P_C, dtype=float).reshape(-1, 3)
        front = P_C[:, 2] > 0
        z = np.where(front, P_C[:, 2], 1.0)
        return self.normalized_to_pixel(P_C[:, :2] / z[:, None]), front

    def in_image(self, uv: np.ndarray, border: float = 0.0) -> np.ndarray:
        """Mask of pixels inside the image (all True when the resolution is unknown)."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        if self.resolution is None:
            return np.ones(uv.shape[0], bool)
        w, h = self.resolution
        return np.logical_and.reduce((uv >= border) & (uv <= (w - 1 - border, h - 1 - border)), axis=1)


# EuRoC cam0 (VI-Sensor MT9M034) of cam0/sensor.yaml, and its T_BS (the camera pose in the body frame).
EUROC_CAM0 = CameraModel(
    intrinsics=(458.654, 457.296, 367.215, 248.375),
    distortion_model="radial-tangential",
    distortion=(-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05),
    resolution=(752, 480),
)
EUROC_T_BC = np.array([
    [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975],
    [0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768],
    [-0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949],
    [0.0, 0.0, 0.0, 1.0],
])
EUROC_CAMERA_RATE_HZ = 20.0
