"""Readers that turn what labs record (CSV, MATLAB, ROS bags) into robconf logs."""
