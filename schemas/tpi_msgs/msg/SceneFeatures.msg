# tpi_msgs/msg/SceneFeatures
# Keypoints seen by one camera (header.frame_id), with descriptors and what each one is for.

# Roles, the values of tpi_logs.template.Role
uint8 TARGET=0
uint8 START=1
uint8 WAYPOINT=2
uint8 BACKGROUND=3
uint8 OBSTACLE=4

std_msgs/Header header

# Keypoint positions in pixels (z = 0)
geometry_msgs/Point[] positions

# true if positions are undistorted, rectified pixels of the camera's P; false if raw pixels
bool rectified

# Keypoint diameter in pixels and orientation in degrees (OpenCV KeyPoint.size and .angle)
float32[] sizes
float32[] angles

# One role per keypoint (constants above)
uint8[] roles

# Descriptors, row-major: keypoint i is descriptors[i * descriptor_length : (i + 1) * descriptor_length]
string descriptor_type
uint32 descriptor_length
float32[] descriptors
