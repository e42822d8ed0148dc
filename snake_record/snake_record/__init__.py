"""Recorder and player of rosbag2-compatible MCAP bags."""
