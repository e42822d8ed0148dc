"""Rectilinear gait: one module moves at a time, the others are static support.

The body lies straight. Phase 1 protrudes lin_1 by l (the head moves forward
by l); phase k (2..N-1) retracts lin_{k-1} while protruding lin_k, so module k
moves forward by l between static neighbours; phase N retracts lin_{N-1} and
the tail follows. Every module moves l once per cycle. The paper used
l = 40 mm (gait.linear_protrusion:=0.04).
"""

from __future__ import annotations

import numpy as np

from snake_gait.geometry import Geometry


def keyframes(geometry: Geometry):
    """(joint vectors at the N + 1 phase boundaries, phase names, anchored masks)."""
    geometry.check_fits_pipe()
    n = geometry.module_count
    joints = n - 1
    protrusion = geometry.linear_protrusion
    frames = []
    for k in range(n + 1):
        q = np.zeros(2 * joints)
        if 1 <= k <= joints:
            q[joints + k - 1] = protrusion  # lin_k protruded after phase k
        frames.append(q)
    names = [f"move_module_{k}" for k in range(1, n + 1)]
    masks = [tuple(j != k for j in range(n)) for k in range(n)]
    return frames, names, masks
