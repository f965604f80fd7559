"""A synthetic stereo world that records the paper's five grasping experiments as logs."""
