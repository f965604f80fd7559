"""From pixels to points: undistortion, marker colours, scene features, stereo triangulation."""

from tpi_logs.vision.features import assign_roles, extract_features, scene_features
from tpi_logs.vision.markers import (
    DEFAULT_MARKER_CLASSES,
    ColourClass,
    Gap,
    Patch,
    detect_markers,
    detect_patch,
    fill_gaps,
)
from tpi_logs.vision.smoothing import SMOOTHING_PX, smooth_path
from tpi_logs.vision.stereo import project, stereo_match, triangulate
from tpi_logs.vision.undistort import distort_points, undistort_image, undistort_points

__all__ = [
    "DEFAULT_MARKER_CLASSES",
    "SMOOTHING_PX",
    "ColourClass",
    "Gap",
    "Patch",
    "assign_roles",
    "detect_markers",
    "detect_patch",
    "distort_points",
    "extract_features",
    "fill_gaps",
    "project",
    "scene_features",
    "smooth_path",
    "stereo_match",
    "triangulate",
    "undistort_image",
    "undistort_points",
]
