"""From pixels to points: undistortion, marker colours, scene features, stereo triangulation."""
