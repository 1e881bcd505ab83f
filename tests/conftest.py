"""The cross-package and process tests: DDS on this machine and a domain of this run's own,
before anything initialises rclpy."""

from ridecomfort_ros.testing import configure_test_environment

configure_test_environment()
