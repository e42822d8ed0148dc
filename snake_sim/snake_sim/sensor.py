"""Head distance sensor: range along the pipe from the head's front to the pipe end."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RangeSensor:
    """The head's range sensor: distance to a target along the pipe, with noise."""

    target_x: float  # m, x of the pipe end or obstacle in the pipe frame
    min_range: float
    max_range: float
    noise: float  # m, standard deviation

    def measure(self, head_x: float, rng: np.random.Generator) -> float:
        """Reading as sensor_msgs/Range defines it (REP 117): -inf closer than
        min_range, +inf when nothing is within max_range."""
        true = self.target_x - head_x
        if true < self.min_range:
            return -math.inf
        if true > self.max_range:
            return math.inf
        reading = true + (rng.normal(0.0, self.noise) if self.noise > 0 else 0.0)
        return float(min(max(reading, self.min_range), self.max_range))
