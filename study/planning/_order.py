"""A measuring order: the planned poses visited along a short joint-space path.

The robot moves from pose to pose; the time a measurement takes grows with the joint
travel between consecutive poses. The path length here is the sum of the Euclidean norms
of the joint-angle differences (rad), the poses visited once each, start and end free (an
open path). Nearest neighbour from every start, then 2-opt (reverse a stretch of the path
while that shortens it) gives a path within a few percent of the shortest for tens of
poses, in milliseconds.

Example:
    >>> import numpy as np
    >>> q = np.array([[0.0] * 6, [2.0] + [0.0] * 5, [1.0] + [0.0] * 5, [3.0] + [0.0] * 5])
    >>> order = measuring_order(q)
    >>> q[order, 0].tolist() in ([0.0, 1.0, 2.0, 3.0], [3.0, 2.0, 1.0, 0.0])
    True
    >>> float(path_length(q[order]))
    3.0
"""

from __future__ import annotations

import numpy as np

from study.kinematics import N_JOINTS


def distances(q: np.ndarray, n_joints: int = N_JOINTS) -> np.ndarray:
    """Shape (N, N): the joint-space distance between every two poses of q (N, n_joints), rad.

    Columns past ``n_joints`` (a payload, kg) are no travel.
    """
    q = np.asarray(q, dtype=float)[:, :n_joints]
    return np.linalg.norm(q[:, None, :] - q[None, :, :], axis=2)


def path_length(q_ordered: np.ndarray, n_joints: int = N_JOINTS) -> float:
    """The joint travel visiting q_ordered (N, n_joints) in its row order, rad."""
    q_ordered = np.asarray(q_ordered, dtype=float)[:, :n_joints]
    return float(np.sum(np.linalg.norm(np.diff(q_ordered, axis=0), axis=1)))


def nearest_neighbour(distance: np.ndarray, start: int = 0) -> np.ndarray:
    """An open path (N,) from ``start``, always to the nearest pose not yet visited."""
    n = len(distance)
    order = [start]
    free = np.ones(n, bool)
    free[start] = False
    for _ in range(n - 1):
        row = np.where(free, distance[order[-1]], np.inf)
        order.append(int(np.argmin(row)))
        free[order[-1]] = False
    return np.array(order, int)


def _length(distance: np.ndarray, order: np.ndarray) -> float:
    return float(np.sum(distance[order[:-1], order[1:]]))


def two_opt(distance: np.ndarray, order: np.ndarray) -> np.ndarray:
    """Reverse stretches of an open path while one shortens it (first improvement)."""
    order = np.array(order, int)
    n = len(order)
    improved = True
    while improved:
        improved = False
        for i in range(n - 1):
            for j in range(i + 1, n):
                # reversing order[i..j] changes the edges (i-1, i) and (j, j+1)
                before = (distance[order[i - 1], order[i]] if i > 0 else 0.0) + (
                    distance[order[j], order[j + 1]] if j < n - 1 else 0.0
                )
                after = (distance[order[i - 1], order[j]] if i > 0 else 0.0) + (
                    distance[order[i], order[j + 1]] if j < n - 1 else 0.0
                )
                if after < before - 1e-12:
                    order[i : j + 1] = order[i : j + 1][::-1]
                    improved = True
    return order


def measuring_order(q: np.ndarray, n_joints: int = N_JOINTS) -> np.ndarray:
    """Indices (N,) ordering the poses q (N, n_joints) along a short open joint-space path."""
    distance = distances(q, n_joints)
    if len(q) < 3:
        return np.arange(len(q))
    tours = [nearest_neighbour(distance, start) for start in range(len(q))]
    best = min(tours, key=lambda order: _length(distance, order))
    return two_opt(distance, best)


def nearest_neighbour_length(distance: np.ndarray) -> float:
    """The length of the nearest-neighbour path from pose 0: a quick estimate, rad."""
    return _length(distance, nearest_neighbour(distance, 0))
