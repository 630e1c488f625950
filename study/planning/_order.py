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


def _nearest_from_every_start(distance: np.ndarray) -> np.ndarray:
    """Shape (N, N): row s is :func:`nearest_neighbour` from start s, all starts at once."""
    n = len(distance)
    rows = np.arange(n)
    order = np.empty((n, n), int)
    order[:, 0] = rows
    free = np.ones((n, n), bool)
    free[rows, rows] = False
    for k in range(1, n):
        step = np.where(free, distance[order[:, k - 1]], np.inf)
        order[:, k] = np.argmin(step, axis=1)
        free[rows, order[:, k]] = False
    return order


def two_opt(distance: np.ndarray, order: np.ndarray) -> np.ndarray:
    """Reverse the stretch of an open path that shortens it most, while one does."""
    order = np.array(order, int)
    n = len(order)
    upper = np.triu(np.ones((n, n), bool), 1)
    while n > 2:
        d = distance[np.ix_(order, order)]
        edge = np.diagonal(d, 1)  # edge k joins positions k and k+1
        # reversing positions i..j swaps the edges (i-1, i), (j, j+1) for (i-1, j), (i, j+1)
        before = np.concatenate([[0.0], edge])[:, None] + np.concatenate([edge, [0.0]])[None, :]
        after = np.vstack([np.zeros(n), d[:-1]]) + np.hstack([d[:, 1:], np.zeros((n, 1))])
        gain = np.where(upper, before - after, -np.inf)
        best = int(np.argmax(gain))
        if gain.flat[best] <= 1e-12:
            break
        i, j = divmod(best, n)
        order[i : j + 1] = order[i : j + 1][::-1]
    return order


def measuring_order(q: np.ndarray, n_joints: int = N_JOINTS) -> np.ndarray:
    """Indices (N,) ordering the poses q (N, n_joints) along a short open joint-space path."""
    distance = distances(q, n_joints)
    if len(q) < 3:
        return np.arange(len(q))
    tours = _nearest_from_every_start(distance)
    lengths = distance[tours[:, :-1], tours[:, 1:]].sum(axis=1)
    return two_opt(distance, tours[int(np.argmin(lengths))])


def measuring_path_rad(q: np.ndarray, n_joints: int = N_JOINTS) -> float:
    """The joint travel of q's measuring order (:func:`measuring_order`), rad.

    The one path length of a plan: the GA ranks by it, ``plan.json`` and the plot report it.
    """
    q = np.asarray(q, dtype=float)
    return path_length(q[measuring_order(q, n_joints)], n_joints)
