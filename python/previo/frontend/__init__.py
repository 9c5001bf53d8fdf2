"""Feature-tracking front-end: bucketed corners, pyramidal KLT with a forward-backward check, RANSAC on
undistorted points, gyro-aided prediction (or sparse image alignment), track bookkeeping, keyframe
selection, optional stereo, optional re-observation of old landmarks from a landmark map. See
docs/frontend.md."""

from previo.frontend.camera_points import CameraPoints
from previo.frontend.config import FrontendConfig
from previo.frontend.gyro import body_rotation, camera_rotation
from previo.frontend.map_points import LandmarkMap
from previo.frontend.stereo import StereoMatcher, StereoResult
from previo.frontend.tracker import FrameStats, FrameTracks, Frontend

__all__ = ["CameraPoints", "FrameStats", "FrameTracks", "Frontend", "FrontendConfig", "LandmarkMap", "StereoMatcher",
           "StereoResult", "body_rotation", "camera_rotation"]
