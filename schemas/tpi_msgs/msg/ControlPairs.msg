# tpi_msgs/msg/ControlPairs
# The control points of a warp: template points and the task points they map to (paper, III).

# Roles, the values of tpi_logs.template.Role
uint8 TARGET=0
uint8 START=1
uint8 WAYPOINT=2
uint8 BACKGROUND=3
uint8 OBSTACLE=4

std_msgs/Header header

# "left" or "right" for image control points (pixels, z = 0); "" for 3-D points (metres)
string camera

# template_points[i] maps to task_points[i]
geometry_msgs/Point[] template_points
geometry_msgs/Point[] task_points

# One role per pair (constants above)
uint8[] roles
