"""Shared robot parameters, joint naming and the rclpy parameter helpers every snake node uses."""
