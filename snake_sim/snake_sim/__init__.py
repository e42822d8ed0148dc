"""Kinematic, quasi-static simulator of the snake robot in a pipe; the kinematic_sim node."""
