"""The bottom of the suite: constants and conversions every package shares (numpy only, no ROS)."""
