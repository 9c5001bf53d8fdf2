"""Feature-tracking front-end (issue 7): bucketed corners, pyramidal KLT with a forward-backward check,
RANSAC on undistorted points, gyro-aided prediction, track bookkeeping, keyframe selection, optional stereo.
See docs/frontend.md."""

from previo.frontend.camera_points import CameraPoints
from previo.frontend.config import FrontendConfig
from previo.frontend.gyro import body_rotation, camera_rotation
from previo.frontend.stereo import StereoMatcher, StereoResult
from previo.frontend.tracker import FrameStats, FrameTracks, Frontend

__all__ = ["CameraPoints", "FrameStats", "FrameTracks", "Frontend", "FrontendConfig", "StereoMatcher",
           "StereoResult", "body_rotation", "camera_rotation"]
