# tpi_msgs/msg/TrackedMarkers
# Positions of named markers at one instant: 2-D pixels of one camera (z = 0) or 3-D points in
# metres (header.frame_id says which frame).

std_msgs/Header header

# Marker names, e.g. shoulder, elbow, wrist, hand (proximal to distal)
string[] names

# One position per name
geometry_msgs/Point[] positions

# One flag per name; false when the marker is occluded or was not found (position undefined)
bool[] visible

# For 2-D pixels: true if positions are undistorted, rectified pixels of the camera's P,
# false if they are raw (distorted) image pixels
bool rectified
