"""Fifth-order polynomial joint trajectories (the paper's per-phase interpolation).

q(t) = a0 + a1 t + a2 t^2 + a3 t^3 + a4 t^4 + a5 t^5 on 0 <= t <= T, fixed by the
start and end position, velocity and acceleration. All functions work on
numpy arrays of joints at once (last axis: joints).
"""

from __future__ import annotations

import numpy as np

# A rest-to-rest quintic peaks at t = T/2 with velocity 15/8 * (q1 - q0) / T.
REST_TO_REST_PEAK_SPEED = 15.0 / 8.0


def quintic_coefficients(q0, q1, duration, v0=0.0, v1=0.0, a0=0.0, a1=0.0) -> np.ndarray:
    """Coefficients a0..a5 (shape (6, joints)) meeting the six boundary conditions."""
    q0, q1, v0, v1, a0, a1 = np.broadcast_arrays(
        *(np.asarray(x, float) for x in (q0, q1, v0, v1, a0, a1))
    )
    T = float(duration)
    if not T > 0.0:
        raise ValueError(f"a quintic needs a positive duration, got {duration}")
    h = q1 - q0
    c3 = (20.0 * h - (8.0 * v1 + 12.0 * v0) * T - (3.0 * a0 - a1) * T**2) / (2.0 * T**3)
    c4 = (-30.0 * h + (14.0 * v1 + 16.0 * v0) * T + (3.0 * a0 - 2.0 * a1) * T**2) / (2.0 * T**4)
    c5 = (12.0 * h - 6.0 * (v1 + v0) * T - (a0 - a1) * T**2) / (2.0 * T**5)
    return np.stack([q0, v0, a0 / 2.0, c3, c4, c5])


def evaluate(coefficients: np.ndarray, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration at times t (shape (times, joints))."""
    c = np.asarray(coefficients, float)
    t = np.atleast_1d(np.asarray(t, float))[:, None]
    q = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))))
    qd = c[1] + t * (2 * c[2] + t * (3 * c[3] + t * (4 * c[4] + t * 5 * c[5])))
    qdd = 2 * c[2] + t * (6 * c[3] + t * (12 * c[4] + t * 20 * c[5]))
    return q, qd, qdd


def rest_to_rest_duration(q0, q1, speed_limits) -> float:
    """Shortest T for which a rest-to-rest quintic keeps |qd| <= speed_limits."""
    delta = np.abs(np.asarray(q1, float) - np.asarray(q0, float))
    speeds = np.broadcast_to(np.asarray(speed_limits, float), delta.shape)
    if np.any(speeds <= 0.0):
        raise ValueError("speed limits must be positive")
    if delta.size == 0:
        return 0.0
    return float(np.max(REST_TO_REST_PEAK_SPEED * delta / speeds))
