"""Reading and writing logs (MCAP, ROS 2 bags, ROS 1 bags) under the tpi-logs log contract."""
