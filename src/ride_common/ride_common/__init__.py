"""The bottom of the suite: constants, conversions and the parameter row type every package shares (no ROS)."""
