"""Planar kinematics of the link model: N modules head first, joint i between i and i+1.

Module i is a segment of length L + s_i (its body L and the rod of linear joint
i behind it; the tail has no rod) with heading theta_i from +x. theta_1 is the
body's base heading and theta_{i+1} = theta_i + q_i (rev_i, CCW positive). The
points P_0 (head front) .. P_N (tail end) are where the module ends meet the
walls; the module centre (where its mass sits) is the middle of its body.
"""

from __future__ import annotations

import numpy as np


def headings(theta0: float, q: np.ndarray) -> np.ndarray:
    """Module headings phi_k from the first module's theta0 and the revolute joints."""
    return theta0 + np.concatenate(([0.0], np.cumsum(q)))


def segment_lengths(length: float, s: np.ndarray) -> np.ndarray:
    """Each module's length along the chain with its linear joint's protrusion."""
    return length + np.concatenate((s, [0.0]))


def points(
    head: tuple[float, float], theta0: float, q: np.ndarray, s: np.ndarray, length: float
) -> tuple[np.ndarray, np.ndarray]:
    """x and y of P_0..P_N."""
    th = headings(theta0, q)
    ell = segment_lengths(length, s)
    x = head[0] - np.concatenate(([0.0], np.cumsum(ell * np.cos(th))))
    y = head[1] - np.concatenate(([0.0], np.cumsum(ell * np.sin(th))))
    return x, y


def centres(px: np.ndarray, py: np.ndarray, theta: np.ndarray, length: float):
    """Centre of each module body (half a body length behind its front point)."""
    return px[:-1] - 0.5 * length * np.cos(theta), py[:-1] - 0.5 * length * np.sin(theta)


def lateral_jacobian(theta: np.ndarray, ell: np.ndarray) -> np.ndarray:
    """d y_k / d (y0, theta0, q_1..q_{N-1}) for k = 0..N, shape (N+1, N+1)."""
    n = theta.size
    c = np.concatenate(([0.0], np.cumsum(ell * np.cos(theta))))  # C_k
    jac = np.zeros((n + 1, n + 1))
    jac[:, 0] = 1.0
    jac[:, 1] = -c
    # d y_k / d q_j = -(C_k - C_j) for k > j (j = 1..N-1)
    ck = c[:, None]
    cj = c[None, 1:n]
    k_idx = np.arange(n + 1)[:, None]
    j_idx = np.arange(1, n)[None, :]
    jac[:, 2:] = np.where(k_idx > j_idx, -(ck - cj), 0.0)
    return jac


def contact_points(
    head: tuple[float, float], theta0: float, q: np.ndarray, s: np.ndarray, length: float
) -> tuple[np.ndarray, np.ndarray]:
    """x and y of the module bodies' ends F_1, B_1, F_2, B_2, .., F_N, B_N.

    F_i = P_{i-1} is module i's front; B_i, a body length behind it, its rear.
    The rod of linear joint i runs from B_i to P_i = F_{i+1} and, thinner than
    the body, touches no wall: walls act on the bodies' ends only."""
    px, py = points(head, theta0, q, s, length)
    th = headings(theta0, q)
    x = np.empty(2 * th.size)
    y = np.empty(2 * th.size)
    x[0::2], y[0::2] = px[:-1], py[:-1]
    x[1::2] = px[:-1] - length * np.cos(th)
    y[1::2] = py[:-1] - length * np.sin(th)
    return x, y


def contact_jacobian(theta: np.ndarray, ell: np.ndarray, length: float) -> np.ndarray:
    """d y / d (y0, theta0, q_1..q_{N-1}) of contact_points(), shape (2N, N+1)."""
    n = theta.size
    jp = lateral_jacobian(theta, ell)
    jac = np.empty((2 * n, n + 1))
    jac[0::2] = jp[:-1]
    # d theta_i / d z: 1 for theta0 and for q_j with j < i (0-based module i)
    dtheta = np.zeros((n, n + 1))
    dtheta[:, 1] = 1.0
    dtheta[:, 2:] = np.tri(n, n - 1, k=-1)
    jac[1::2] = jp[:-1] - (length * np.cos(theta))[:, None] * dtheta
    return jac
