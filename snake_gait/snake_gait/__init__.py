"""Concertina and rectilinear gaits, anchoring curves and quintic joint trajectories; the gait_planner node."""
