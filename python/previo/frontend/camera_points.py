"""The front-end's camera: an OpenCV adapter of the one camera model, previo.datasets.CameraModel.

CameraPoints holds a CameraModel (its names and checks: DISTORTION_MODELS in datasets/camera.py) with a
known resolution, and computes the same maps with OpenCV, which is faster on the tracker's batches:
radial-tangential is OpenCV's 4-coefficient model, equidistant its fisheye model. Undistortion iterates until
the point reprojects within 1e-12 px (radial-tangential) or the angle's Newton step is below 1e-14 rad
(equidistant): OpenCV's default 5 iterations leave ~0.3 px at the corners of the EuRoC cam0 image, too much
for a tracker whose errors are a tenth of a pixel. A tighter pixel tolerance is not reachable: pixel
coordinates near 750 round at ~1e-13 px, and points that never get below it run to the 100-iteration cap
(1e-14 px took 3x the time of 1e-12 px, for results within 2e-12 px; docs/measurements/frontend_speed.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from previo.datasets.camera import CameraModel

_CRITERIA_PX = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)  # reprojection error [px]
_CRITERIA_RAD = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-14)  # Newton step in the angle [rad]


def homogeneous(x: np.ndarray) -> np.ndarray:
    """(N, 2) -> (N, 3) with a last column of ones (np.c_ costs ~10 us of Python per call, np.ones ~1 us)."""
    h = np.empty((len(x), 3))
    h[:, :2] = x
    h[:, 2] = 1.0
    return h


def row_norms(x: np.ndarray) -> np.ndarray:
    """np.linalg.norm(x, axis=1) of a real (N, k) array, the same values (in its dtype), without its ~3 us
    of Python per call."""
    return np.sqrt(np.add.reduce(x * x, axis=1))


def median(x) -> float:
    """np.median of a 1-D array or list of finite numbers, the same value, without its ~10 us of Python
    per call."""
    s = np.array(x, dtype=np.float64)  # a copy, sorted in place (np.sort's Python wrapper costs ~2 us)
    s.sort()
    n = len(s)
    return float("nan") if n == 0 else float(0.5 * (s[(n - 1) // 2] + s[n // 2]))


def _field(cal, name, *alternatives):
    """A calibration field from a dict or an object (the first of name and alternatives it has)."""
    has = (lambda n: n in cal) if isinstance(cal, dict) else (lambda n: hasattr(cal, n))
    for n in (name, *alternatives):
        if has(n):
            return cal[n] if isinstance(cal, dict) else getattr(cal, n)
    kind = "camera calibration" if isinstance(cal, dict) else f"camera calibration {type(cal).__name__}"
    raise ValueError(f"{kind} has no field '{name}'")


@dataclass(frozen=True)
class CameraPoints:
    """OpenCV adapter of a CameraModel whose resolution is known (the tracker needs the image size)."""

    model: CameraModel

    def __post_init__(self):
        if not isinstance(self.model, CameraModel):
            raise TypeError(f"CameraPoints adapts a CameraModel, got {type(self.model).__name__}")
        if self.model.resolution is None:
            raise ValueError("the front-end needs the camera's resolution (width, height); the calibration has none")

    @classmethod
    def from_calibration(cls, cal) -> CameraPoints:
        """From a CameraModel, a Calibration (its .camera), a CameraPoints, or any object or dict with the
        fields of a camera sensor.yaml: intrinsics, distortion_model, distortion_coefficients (or
        distortion), resolution."""
        if isinstance(cal, CameraPoints):
            return cal
        if hasattr(cal, "camera") and not isinstance(cal, dict):
            cal = cal.camera
        if not isinstance(cal, CameraModel):
            cal = CameraModel(intrinsics=_field(cal, "intrinsics"), distortion_model=_field(cal, "distortion_model"),
                              distortion=_field(cal, "distortion_coefficients", "distortion"),
                              resolution=_field(cal, "resolution"))
        return cls(cal)

    @property
    def intrinsics(self) -> tuple:
        return self.model.intrinsics

    @property
    def resolution(self) -> tuple:
        assert self.model.resolution is not None  # checked in __post_init__
        return self.model.resolution

    @property
    def K(self) -> np.ndarray:
        return self._cv[0]

    @cached_property
    def _cv(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K, distortion, zero 3-vector) as read-only arrays for OpenCV, made once (the model is fixed)."""
        arrays = (self.model.K, np.asarray(self.model.distortion, dtype=np.float64), np.zeros(3))
        for a in arrays:
            a.setflags(write=False)
        return arrays

    @cached_property
    def focal(self) -> float:
        """Mean focal length [px]: converts pixel thresholds to normalized units."""
        return 0.5 * (self.intrinsics[0] + self.intrinsics[1])

    def pixel_to_normalized(self, pixels) -> np.ndarray:
        """Distorted pixels (N, 2) -> undistorted normalized coordinates (N, 2) (x/z, y/z)."""
        px = np.ascontiguousarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
        if px.shape[0] == 0:
            return np.zeros((0, 2))
        K, D, _ = self._cv
        if self.model.distortion_model == "equidistant":
            out = cv2.fisheye.undistortPoints(px, K, D, criteria=_CRITERIA_RAD)
        elif self.model.distortion_model == "radial-tangential":
            out = cv2.undistortPoints(px, K, D, criteria=_CRITERIA_PX)
        else:
            fu, fv, cu, cv = self.intrinsics
            return (px.reshape(-1, 2) - (cu, cv)) / (fu, fv)
        return out.reshape(-1, 2)

    def normalized_to_pixel(self, normalized) -> np.ndarray:
        """Undistorted normalized coordinates (N, 2) -> distorted pixels (N, 2)."""
        xn = np.ascontiguousarray(normalized, dtype=np.float64).reshape(-1, 2)
        if xn.shape[0] == 0:
            return np.zeros((0, 2))
        return self.project(homogeneous(xn))

    def project(self, points_c) -> np.ndarray:
        """Points in the camera frame (N, 3), z > 0 -> distorted pixels (N, 2) (the caller keeps the points
        in front; CameraModel.project also returns that mask)."""
        P = np.ascontiguousarray(points_c, dtype=np.float64).reshape(-1, 1, 3)
        if P.shape[0] == 0:
            return np.zeros((0, 2))
        K, D, zero = self._cv
        if self.model.distortion_model == "equidistant":
            out, _ = cv2.fisheye.projectPoints(P, zero, zero, K, D)
        else:
            out, _ = cv2.projectPoints(P, zero, zero, K, D if D.size else None)
        return out.reshape(-1, 2)

    def pixel_jacobian(self, normalized) -> np.ndarray:
        """d pixel / d normalized (N, 2, 2) at undistorted normalized coordinates (N, 2): OpenCV's projection
        Jacobian with respect to the translation, which for the point (x, y, 1) seen with R = I, t = 0 is
        the derivative with respect to the point."""
        xn = np.ascontiguousarray(normalized, dtype=np.float64).reshape(-1, 2)
        P = homogeneous(xn).reshape(-1, 1, 3)
        K, D, zero = self._cv
        if self.model.distortion_model == "equidistant":  # columns: f (2), c (2), k (4), rvec (3), tvec (3), skew
            _, jac = cv2.fisheye.projectPoints(P, zero, zero, K, D)
            cols = slice(11, 13)
        else:  # columns: rvec (3), tvec (3), f (2), c (2), distortion
            _, jac = cv2.projectPoints(P, zero, zero, K, D if D.size else None)
            cols = slice(3, 5)
        return np.asarray(jac)[:, cols].reshape(-1, 2, 2)

    def in_image(self, pixels, border: float = 0.0) -> np.ndarray:
        """Boolean mask of pixels at least `border` px inside the image."""
        return self.model.in_image(pixels, border)
