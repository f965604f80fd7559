# tpi_msgs/msg/Waypoints
# Points the path must pass near and spheres it must avoid, in header.frame_id (metres for 3-D,
# pixels with z = 0 for 2-D).

std_msgs/Header header

# Waypoints and, for each, how close the path must come (same unit as the points)
geometry_msgs/Point[] points
float64[] tolerances

# Obstacles as spheres: centre and radius (same unit as the points)
geometry_msgs/Point[] obstacle_centres
float64[] obstacle_radii
