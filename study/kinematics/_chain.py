"""The serial chain, written once: start · Π_j (link_j · Rz(q_j)) · end, for any math library.

Link ``i`` of a modified D-H table (1-based, as in the paper's eq. 2) is

    Rx(alpha_{i-1}) · Dx(a_{i-1}) · Rz(theta_i + q_i) · Dz(d_i),

angles in rad, lengths in m. :func:`chain` multiplies the factors of every link in order,
with the product of a :class:`~study.kinematics.Math` namespace: on nested lists of NumPy
arrays (a population × poses batch), of CasADi symbols (the exact Jacobian), or on (4, 4)
NumPy arrays (one configuration). The calibration models, the frame poses, the batched
tool positions and the geometric Jacobian are all this chain; the C kernel of
:mod:`study.kinematics` and Pinocchio are checked against it in the tests.

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> robot = load_robot("ur5")
    >>> frame_poses(robot.dh, np.zeros(6))[-1][:3, 3].round(5)
    array([-0.81725, -0.19145, -0.00549])
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ._dh import N_JOINTS, DHTable
from ._transforms import MATRIX, NUMPY, Math, dh_factors, dh_link


def chain(
    links: Sequence[Sequence[Any]],
    math: Math,
    start: Any = None,
    end: Sequence[Any] = (),
) -> Any:
    """The product start · links[0][0] · links[0][1] · ... · end[-1], left to right.

    Args:
        links: per joint, its factors in order (the joint rotation included, if any).
        math: the namespace whose ``mul`` multiplies the factors.
        start: the first factor (default: the first factor of ``links``).
        end: factors after the last link (e.g. the tool).

    Returns:
        The composed transform, in the namespace's matrix type.
    """
    pose = start
    for factors in links:
        for factor in factors:
            pose = factor if pose is None else math.mul(pose, factor)
    for factor in end:
        pose = factor if pose is None else math.mul(pose, factor)
    return pose


def chain_frames(links: Sequence[Sequence[Any]], math: Math, start: Any) -> list[list[Any]]:
    """Every intermediate pose of :func:`chain`: ``out[j][k]`` is the pose after factor k of link j."""
    pose, out = start, []
    for factors in links:
        after = []
        for factor in factors:
            pose = math.mul(pose, factor)
            after.append(pose)
        out.append(after)
    return out


def carry_point(links: Sequence[Sequence[Any]], point: Any, math: Math) -> Any:
    """The product links[0][0] · ... · links[-1][-1] · point, evaluated from the right.

    A point of the last frame carried back to the first, factor by factor (the order of
    the C kernel): cheaper than composing the transforms when only the point is wanted.

    Args:
        links: per joint, its factors in order.
        point: a ``4 x 1`` nested column (x, y, z, 1).
        math: the namespace whose ``mul`` applies the factors.

    Returns:
        The point in the first frame, ``4 x 1``.
    """
    for factors in reversed(links):
        for factor in reversed(factors):
            point = math.mul(factor, point)
    return point


def link_transform(alpha: float, a: float, theta: float, d: float) -> np.ndarray:
    """Shape (4, 4): Rx(alpha) Dx(a) Rz(theta) Dz(d), the homogeneous link transform (rad, m)."""
    return dh_link(alpha, a, theta, d, MATRIX)


def frame_poses(table: DHTable, q: np.ndarray) -> list[np.ndarray]:
    """The poses of D-H frames 1..6 in frame 0 at one configuration.

    Args:
        table: a D-H table (already perturbed if wanted).
        q: shape (6,), rad.

    Returns:
        Six arrays of shape (4, 4), m.
    """
    links = [
        [link_transform(table.alpha_rad[i], table.a_m[i], table.theta_rad[i] + q[i], table.d_m[i])]
        for i in range(N_JOINTS)
    ]
    return [after[-1] for after in chain_frames(links, MATRIX, np.eye(4))]


def batched_tool_positions(
    table: DHTable, q: np.ndarray, offsets: np.ndarray, tool_point_m: np.ndarray | None = None
) -> np.ndarray:
    """Tool positions for many offset vectors at many configurations, in NumPy.

    The chain runs on entries of shape (P, N); the joint trigonometry is computed once per
    pose and shared by every offset vector (cos(θ + q) by the angle sum).

    Args:
        table: the nominal D-H table.
        q: shape (N, 6), joint angles in rad.
        offsets: shape (P, 24), D-H offset vectors (order of :func:`parameter_names`).
        tool_point_m: shape (3,), the tool point in D-H frame 6, m (default: its origin).

    Returns:
        Shape (P, N, 3): positions in the base frame, m.
    """
    q = np.asarray(q, dtype=float)
    offsets = np.atleast_2d(np.asarray(offsets, dtype=float))
    p = offsets + table.to_vector()  # (P, 24)
    alpha, a, theta, d = (p[:, None, k * N_JOINTS : (k + 1) * N_JOINTS] for k in range(4))
    cq, sq = np.cos(q), np.sin(q)  # (N, 6), shared by the population
    ct, st = np.cos(theta), np.sin(theta)  # (P, 1, 6)
    ca, sa = np.cos(alpha), np.sin(alpha)
    links = []
    for i in range(N_JOINTS):
        cos_phi = ct[..., i] * cq[:, i] - st[..., i] * sq[:, i]
        sin_phi = st[..., i] * cq[:, i] + ct[..., i] * sq[:, i]
        links.append(dh_factors(ca[..., i], sa[..., i], a[..., i], cos_phi, sin_phi, d[..., i]))
    tool = np.zeros(3) if tool_point_m is None else np.asarray(tool_point_m, dtype=float)
    start = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]]
    point = [[tool[0]], [tool[1]], [tool[2]], [1.0]]
    pose = chain(links, NUMPY, start, end=[point])
    out = np.empty((offsets.shape[0], q.shape[0], 3))
    for k in range(3):
        out[..., k] = pose[k][0]
    return out
