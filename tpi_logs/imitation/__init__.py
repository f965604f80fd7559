"""The planner of the paper: warp, candidate cloud, minimum-energy route, plan adjustment."""
