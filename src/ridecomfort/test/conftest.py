"""DDS on this machine and a domain of this run's own, before anything initialises rclpy; the
library's test helpers importable (the CLI's tests of road-free ``identify`` drive the same
perturbed vehicles as ride_analysis's own tests)."""

from pathlib import Path
import sys

from ridecomfort_ros.testing import configure_test_environment

configure_test_environment()
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'ride_analysis' / 'test'))
