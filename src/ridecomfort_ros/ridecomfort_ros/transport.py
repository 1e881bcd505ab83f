"""DDS stays on this machine unless the user says otherwise."""

from __future__ import annotations

import os


def configure_transport(environ=os.environ) -> str | None:
    """Default ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (before ``rclpy.init``)."""
    environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return None
