"""Pixel <-> undistorted normalized coordinates for the front-end (thin layer over OpenCV).

Models, named as Kalibr / EuRoC sensor.yaml names them:
- ``radial-tangential`` (alias ``radtan``): pinhole with k1, k2, p1, p2 (OpenCV's 4-coefficient model);
- ``equidistant`` (alias ``fisheye``): Kannala-Brandt k1..k4 (OpenCV's fisheye model);
- ``none``: undistorted pinhole.
Undistortion iterates to 1e-14 (OpenCV's default 5 iterations leave ~0.3 px at the corners of the EuRoC
cam0 image, too much for a tracker whose errors are a tenth of a pixel).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

_ALIASES = {
    "radial-tangential": "radtan",
    "radtan": "radtan",
    "equidistant": "equidistant",
    "fisheye": "equidistant",
    "none": "none",
    "pinhole": "none",
}
_N_COEFFS = {"radtan": 4, "equidistant": 4, "none": 0}
_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-14)


def homogeneous(x: np.ndarray) -> np.ndarray:
    """(N, 2) -> (N, 3) with a last column of ones (np.c_ costs ~10 us of Python per call)."""
    h = np.ones((len(x), 3))
    h[:, :2] = x
    return h


def median(x) -> float:
    """np.median of a 1-D array or list of finite numbers, the same value, without its ~10 us of Python
    per call."""
    s = np.sort(np.asarray(x, dtype=np.float64))
    n = len(s)
    return float("nan") if n == 0 else float(0.5 * (s[(n - 1) // 2] + s[n // 2]))


def _field(cal, name):
    if isinstance(cal, dict):
        if name not in cal:
            raise ValueError(f"camera calibration has no field '{name}'")
        return cal[name]
    if not hasattr(cal, name):
        raise ValueError(f"camera calibration {type(cal).__name__} has no field '{name}'")
    return getattr(cal, name)


@dataclass(frozen=True)
class CameraPoints:
    """Intrinsics (fu, fv, cu, cv), distortion model and coefficients, image size (width, height)."""

    intrinsics: tuple
    distortion_model: str
    distortion_coefficients: tuple
    resolution: tuple

    def __post_init__(self):
        intr = np.asarray(self.intrinsics, dtype=float).ravel()
        if intr.size != 4 or not np.all(np.isfinite(intr)) or intr[0] <= 0 or intr[1] <= 0:
            raise ValueError(f"intrinsics must be 4 finite numbers fu, fv, cu, cv with fu, fv > 0, got {self.intrinsics}")
        model = _ALIASES.get(str(self.distortion_model).lower())
        if model is None:
            raise ValueError(
                f"distortion_model '{self.distortion_model}' is not supported (use radial-tangential or equidistant)")
        coeffs = np.asarray(self.distortion_coefficients, dtype=float).ravel()
        if coeffs.size != _N_COEFFS[model] or not np.all(np.isfinite(coeffs)):
            raise ValueError(f"distortion_coefficients for {self.distortion_model} must be {_N_COEFFS[model]} "
                             f"finite numbers, got {list(coeffs)}")
        res = tuple(int(r) for r in self.resolution)
        if len(res) != 2 or min(res) <= 0:
            raise ValueError(f"resolution must be (width, height) > 0, got {self.resolution}")
        object.__setattr__(self, "intrinsics", tuple(intr))
        object.__setattr__(self, "distortion_model", model)
        object.__setattr__(self, "distortion_coefficients", tuple(coeffs))
        object.__setattr__(self, "resolution", res)

    @classmethod
    def from_calibration(cls, cal) -> CameraPoints:
        """From a previo.datasets CameraModel or Calibration (its .camera), or any object or dict with
        intrinsics, distortion_model, distortion (or distortion_coefficients, as in sensor.yaml), resolution."""
        if isinstance(cal, CameraPoints):
            return cal
        if hasattr(cal, "camera") and not isinstance(cal, dict):
            cal = cal.camera
        has = (lambda n: n in cal) if isinstance(cal, dict) else (lambda n: hasattr(cal, n))
        coeffs = "distortion_coefficients" if has("distortion_coefficients") else "distortion"
        return cls(_field(cal, "intrinsics"), _field(cal, "distortion_model"), _field(cal, coeffs),
                   _field(cal, "resolution"))

    @property
    def K(self) -> np.ndarray:
        fu, fv, cu, cv = self.intrinsics
        return np.array([[fu, 0.0, cu], [0.0, fv, cv], [0.0, 0.0, 1.0]])

    @property
    def focal(self) -> float:
        """Mean focal length [px]: converts pixel thresholds to normalized units."""
        return 0.5 * (self.intrinsics[0] + self.intrinsics[1])

    def undistort(self, pixels) -> np.ndarray:
        """Distorted pixels (N, 2) -> undistorted normalized coordinates (N, 2) (x/z, y/z)."""
        px = np.ascontiguousarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
        if px.shape[0] == 0:
            return np.zeros((0, 2))
        D = np.asarray(self.distortion_coefficients)
        if self.distortion_model == "equidistant":
            out = cv2.fisheye.undistortPoints(px, self.K, D, criteria=_CRITERIA)
        elif self.distortion_model == "radtan":
            out = cv2.undistortPoints(px, self.K, D, criteria=_CRITERIA)
        else:
            fu, fv, cu, cv = self.intrinsics
            return (px.reshape(-1, 2) - (cu, cv)) / (fu, fv)
        return out.reshape(-1, 2)

    def distort(self, normalized) -> np.ndarray:
        """Undistorted normalized coordinates (N, 2) -> distorted pixels (N, 2)."""
        xn = np.ascontiguousarray(normalized, dtype=np.float64).reshape(-1, 2)
        if xn.shape[0] == 0:
            return np.zeros((0, 2))
        return self.project(homogeneous(xn))

    def project(self, points_c) -> np.ndarray:
        """Points in the camera frame (N, 3), z > 0 -> distorted pixels (N, 2)."""
        P = np.ascontiguousarray(points_c, dtype=np.float64).reshape(-1, 1, 3)
        if P.shape[0] == 0:
            return np.zeros((0, 2))
        D = np.asarray(self.distortion_coefficients)
        zero = np.zeros(3)
        if self.distortion_model == "equidistant":
            out, _ = cv2.fisheye.projectPoints(P, zero, zero, self.K, D)
        else:
            out, _ = cv2.projectPoints(P, zero, zero, self.K, D if D.size else None)
        return out.reshape(-1, 2)

    def pixel_jacobian(self, normalized) -> np.ndarray:
        """d pixel / d normalized (N, 2, 2) at undistorted normalized coordinates (N, 2): OpenCV's projection
        Jacobian with respect to the translation, which for the point (x, y, 1) seen with R = I, t = 0 is
        the derivative with respect to the point."""
        xn = np.ascontiguousarray(normalized, dtype=np.float64).reshape(-1, 2)
        P = homogeneous(xn).reshape(-1, 1, 3)
        D = np.asarray(self.distortion_coefficients)
        zero = np.zeros(3)
        if self.distortion_model == "equidistant":  # columns: f (2), c (2), k (4), rvec (3), tvec (3), skew
            _, jac = cv2.fisheye.projectPoints(P, zero, zero, self.K, D)
            cols = slice(11, 13)
        else:  # columns: rvec (3), tvec (3), f (2), c (2), distortion
            _, jac = cv2.projectPoints(P, zero, zero, self.K, D if D.size else None)
            cols = slice(3, 5)
        return np.asarray(jac)[:, cols].reshape(-1, 2, 2)

    def in_image(self, pixels, border: float = 0.0) -> np.ndarray:
        """Boolean mask of pixels at least `border` px inside the image."""
        px = np.asarray(pixels).reshape(-1, 2)
        w, h = self.resolution
        return ((px[:, 0] >= border) & (px[:, 0] <= w - 1 - border) & (px[:, 1] >= border)
                & (px[:, 1] <= h - 1 - border))
