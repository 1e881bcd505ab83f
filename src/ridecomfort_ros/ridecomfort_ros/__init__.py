"""The suite's shared ROS 2 runtime and message contract (rclpy only, no physics)."""
