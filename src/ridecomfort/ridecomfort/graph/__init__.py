"""The ROS graph driven from a script: its nodes as processes, drives, the services."""
