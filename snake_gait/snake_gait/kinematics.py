"""Planar kinematics of the chain, the convention the gaits are built on.

Modules are numbered from the head (1) to the tail (N); joint i joins module i
and module i + 1. phi_k is the heading of module k: the direction, in the
pipe frame (x along the axis in the direction of travel, y lateral,
counter-clockwise positive), in which module k points towards the head.

    rev_i = phi_{i+1} - phi_i          (rad, 0 = straight; the same as snake_sim.chain)
    length of module k = L + lin_k     (k = 1 .. N-1; module N has no linear joint)

Points P_0 (head tip), P_1 .. P_{N-1} (joints), P_N (tail tip):
P_{k-1} = P_k + (L + lin_k) (cos phi_k, sin phi_k).

The gaits only protrude a linear joint while both modules beside it are
collinear, so the other convention (lin_i lengthening module i + 1) gives the
same joint positions at every phase end.
"""

from __future__ import annotations

import numpy as np


def split(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(revolute, linear) halves of the joint vector q in R^2(N-1)."""
    q = np.asarray(q, float)
    half = q.shape[-1] // 2
    return q[..., :half], q[..., half:]


def headings(q: np.ndarray, tail_heading: float = 0.0) -> np.ndarray:
    """phi_1..phi_N from the joint angles, given the tail module's heading."""
    rev, _ = split(q)
    # phi_k = phi_N - sum_{i >= k} rev_i
    tail_sums = np.concatenate([np.cumsum(rev[::-1])[::-1], [0.0]])
    return tail_heading - tail_sums


def points(
    q: np.ndarray,
    module_length: float,
    tail: tuple[float, float] = (0.0, 0.0),
    tail_heading: float = 0.0,
) -> np.ndarray:
    """P_0 (head tip) .. P_N (tail tip), shape (N + 1, 2), from the tail's pose."""
    _, lin = split(q)
    phi = headings(q, tail_heading)
    lengths = module_length + np.concatenate([lin, [0.0]])
    steps = lengths[:, None] * np.column_stack([np.cos(phi), np.sin(phi)])
    # P_{k-1} = P_k + step_k, accumulated from the tail (P_N) to the head (P_0)
    out = np.zeros((phi.size + 1, 2))
    out[-1] = tail
    out[:-1] = np.asarray(tail) + np.cumsum(steps[::-1], axis=0)[::-1]
    return out
