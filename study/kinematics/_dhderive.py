"""The modified D-H table of any serial arm, derived from its joint axes (common normals).

Craig's modified convention: D-H frame i has its z axis on joint axis i (in the joint's
own direction, so that q keeps its sign), its x axis along the common normal from axis i
to axis i+1 and its origin where that normal meets axis i. Link i (1-based) is

    Rx(alpha_{i-1}) · Dx(a_{i-1}) · Rz(theta_i [+ q_i]) · Dz(d_i [+ q_i]),

q_i added to theta_i for a revolute joint, to d_i for a prismatic one. The axes are
those of a :class:`~study.kinematics.SerialRobot` at q = 0 (Pinocchio's joint placements
in the base frame). Where the convention leaves a choice:

- parallel axes i, i+1: the normal through the point where x_{i-1} meets axis i (d_i = 0);
  collinear ones: x_i = x_{i-1} (a_i = 0, theta_{i+1} = 0);
- the sign of x_i: the one nearer x_{i-1} (|theta_i| <= pi/2, a_i may be negative, as
  the UR tables are written);
- frame 0: on axis 1 at its point nearest the base origin, x_0 = x_1 (alpha_0 = a_0 =
  theta_1 = 0; d_1 is the height of x_1 above it); the fixed ``dh0_in_base`` places it;
- frame n: at the foot of the tool origin on axis n, x_n = x_{n-1} (theta_n = 0); the
  fixed ``tool_in_last`` is the tool frame in it.

**No D-H form:** consecutive axes that are neither parallel (sin of their angle below
:data:`PARALLEL_SIN`) nor met by their common normal within :data:`MAX_REACH_RATIO` times
the arm's reach of the previous origin. Such a pair (axes nearly parallel, a URDF's rounded
angle) has a D-H table whose d runs to kilometres and whose offsets are ill-conditioned:
:func:`dh_from_chain` refuses it with one line naming the robot file and the joints.

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> table = dh_from_chain(load_robot("z1"))
    >>> (np.round(table.alpha_rad, 4) + 0.0).tolist()  # + 0.0: no -0.0
    [0.0, -1.5708, 0.0, 0.0, 1.5708, 1.5708]
    >>> (np.round(table.a_m, 4) + 0.0).tolist(), (np.round(table.d_m, 4) + 0.0).tolist()
    ([0.0, 0.0, -0.35, 0.2253, 0.07, 0.0], [0.1035, 0.0, 0.0, 0.0, 0.0, 0.1002])
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from study.errors import RobotError

from ._chain import chain
from ._transforms import MATRIX, Math, dh_link

#: Axes whose cross product is below this (sin of the angle) are parallel.
PARALLEL_SIN = 1e-12
#: A common normal farther than this many reaches from the previous origin: no D-H form.
MAX_REACH_RATIO = 10.0
#: Each derived link and frame correction reproduces the chain's placements to this, m.
DH_FORM_TOL = 1e-10


@dataclass(frozen=True)
class SerialDH:
    """A derived modified D-H table of n joints and its fixed base and tool transforms.

    Attributes:
        alpha_rad: (n,) alpha_{i-1} of joints 1..n, rad.
        a_m: (n,) a_{i-1}, m.
        theta_rad: (n,) theta_i at q = 0, rad.
        d_m: (n,) d_i at q = 0, m.
        kinds: n of ``"revolute"`` or ``"prismatic"``.
        dh0_in_base: (4, 4) D-H frame 0 in the robot's base frame.
        tool_in_last: (4, 4) the tool frame in D-H frame n.
        aligned_in_dh: n (4, 4): the robot's aligned frame i in D-H frame i (a rotation
            about and a shift along their common z axis, so it commutes with the joint).
    """

    alpha_rad: np.ndarray
    a_m: np.ndarray
    theta_rad: np.ndarray
    d_m: np.ndarray
    kinds: tuple[str, ...]
    dh0_in_base: np.ndarray
    tool_in_last: np.ndarray
    aligned_in_dh: tuple[np.ndarray, ...]

    @property
    def n_joints(self) -> int:
        """The number of joints n."""
        return len(self.kinds)

    def to_vector(self) -> np.ndarray:
        """Shape (4n,): alpha, a, theta, d (the order of ``parameter_names(n)``)."""
        return np.concatenate([self.alpha_rad, self.a_m, self.theta_rad, self.d_m])


def dh_links(table: SerialDH, x: Any, q: Any, math: Math) -> list[list[Any]]:
    """Per joint, its one factor: the link with offsets x and joint value q, composed.

    Args:
        table: the nominal derived table.
        x: 4n entries (floats, NumPy arrays or CasADi symbols), offsets in the order of
            ``parameter_names(n)``: d_alpha, d_a, d_theta, d_d.
        q: n entries, rad (m for a prismatic joint).
        math: the namespace (:data:`~study.kinematics.NUMPY`, ``CASADI`` or ``MATRIX``).

    Returns:
        n lists of one transform each, for :func:`~study.kinematics.chain`.
    """
    n, nominal = table.n_joints, table.to_vector()
    links = []
    for j, kind in enumerate(table.kinds):
        alpha, a, theta, d = (float(nominal[k * n + j]) + x[k * n + j] for k in range(4))
        if kind == "revolute":
            theta = theta + q[j]
        else:
            d = d + q[j]
        links.append([dh_link(alpha, a, theta, d, math)])
    return links


def tool_in_base_from_dh(
    table: SerialDH, q: np.ndarray, offsets: np.ndarray | None = None
) -> np.ndarray:
    """(4, 4) the tool pose in the base frame at q (n,), by the derived table (m)."""
    x = np.zeros(4 * table.n_joints) if offsets is None else np.asarray(offsets, float)
    links = dh_links(table, x, np.asarray(q, float), MATRIX)
    return chain(links, MATRIX, table.dh0_in_base, end=[table.tool_in_last])


def _foot(point: np.ndarray, origin: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The point of the line (origin, z) nearest ``point``."""
    return origin + ((point - origin) @ z) * z


def _signed(x: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The unit x, or -x, whichever is nearer ``reference``."""
    x = x / np.linalg.norm(x)
    return -x if x @ reference < 0 else x


def _normal(
    hit: np.ndarray, axis: tuple[np.ndarray, np.ndarray], nxt: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray | None]:
    """Origin o_i (3,) on ``axis`` and the unsigned x_i (None where free) towards ``nxt``."""
    (p, z), (p2, z2) = axis, nxt
    cross = np.cross(z, z2)
    if np.linalg.norm(cross) >= PARALLEL_SIN:  # skew or intersecting: one common normal
        w = p2 - p
        b = z @ z2
        t = (w @ z - b * (w @ z2)) / (1.0 - b * b)
        return p + t * z, cross
    gap = (p2 - hit) - ((p2 - hit) @ z) * z  # parallel: the normal through the hit
    return hit, (gap if np.linalg.norm(gap) > DH_FORM_TOL else None)


def _frames(robot: Any) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
    """The aligned frames 1..n at q = 0 in the base (n (4, 4)), their D-H frames 0..n, tool."""
    aligned, pose = [], np.eye(4)
    for link in robot.nominal_links:
        pose = pose @ link
        aligned.append(pose)
    tool = aligned[-1] @ robot.tool_in_flange
    axes = [(f[:3, 3], f[:3, 2]) for f in aligned]
    base_x = np.eye(3)[0] if abs(axes[0][1][0]) < 0.9 else np.eye(3)[1]
    reference = _signed(base_x - (base_x @ axes[0][1]) * axes[0][1], base_x)  # x_1's guide
    hit = _foot(np.zeros(3), *axes[0])
    origins, xs, limit = [hit], [], MAX_REACH_RATIO * robot.reach_m
    for i in range(robot.n_joints):
        if i + 1 < robot.n_joints:
            origin, x = _normal(hit, axes[i], axes[i + 1])
            if np.linalg.norm(origin - hit) > limit:
                raise RobotError(_no_form(robot, i, float(np.linalg.norm(origin - hit))))
        else:
            origin, x = _foot(tool[:3, 3], *axes[i]), None
        x = reference if x is None else _signed(x, reference)
        xs.append(x)
        origins.append(origin)
        if i + 1 < robot.n_joints:  # where x_i meets axis i+1: the next hit
            hit = origin + ((axes[i + 1][0] - origin) @ x) * x
        reference = x
    dh = [_frame(xs[0], axes[0][1], origins[0])]
    dh += [_frame(x, axis[1], o) for x, axis, o in zip(xs, axes, origins[1:], strict=True)]
    return aligned, dh, tool


def _frame(x: np.ndarray, z: np.ndarray, origin: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, 0], out[:3, 1], out[:3, 2], out[:3, 3] = x, np.cross(z, x), z, origin
    return out


def _no_form(robot: Any, i: int, distance_m: float) -> str:
    names = robot.joint_names
    return (
        f"{robot.spec.source}: robot {robot.name!r} has no D-H form: the axes of joints "
        f"{names[i]!r} and {names[i + 1]!r} are nearly parallel and their common normal lies "
        f"{distance_m:.3g} m away (over {MAX_REACH_RATIO:g} times the arm's reach); use "
        "--model complete, whose joint errors need no D-H table"
    )


def _mdh_row(link: np.ndarray) -> tuple[float, float, float, float]:
    """(alpha, a, theta, d) of a transform Rx(alpha) Dx(a) Rz(theta) Dz(d)."""
    alpha = float(np.arctan2(-link[1, 2], link[2, 2]))
    theta = float(np.arctan2(-link[0, 1], link[0, 0]))
    d = float(-np.sin(alpha) * link[1, 3] + np.cos(alpha) * link[2, 3])
    return alpha, float(link[0, 3]), theta, d


def _check(matrix: np.ndarray, expected: np.ndarray, robot: Any, what: str) -> None:
    """The construction's own check: the derived link or frame correction is of its form."""
    if not np.allclose(matrix, expected, rtol=0.0, atol=DH_FORM_TOL):
        raise RobotError(
            f"{robot.spec.source}: robot {robot.name!r} has no D-H form: the link derived at "
            f"{what} does not reproduce the URDF's placements to {DH_FORM_TOL:g} m"
        )


def dh_from_chain(robot: Any) -> SerialDH:
    """The modified D-H table of a robot's chain, by common normals (module docstring).

    The table the robot derived once, at loading, from its aligned frames
    (``robot.dh_form``); where it has none, the derivation again, for its one-line refusal.

    Args:
        robot: a :class:`~study.kinematics.Robot`.

    Returns:
        The derived table, its base and tool transforms.

    Raises:
        RobotError: the chain has no D-H form (nearly parallel axes, module docstring).
    """
    return derive_dh(robot) if robot.dh_form is None else robot.dh_form


def derive_dh(robot: Any) -> SerialDH:
    """:func:`dh_from_chain` computed from the robot's current frames (its loading calls it)."""
    aligned, dh, tool = _frames(robot)
    rows, corrections = [], []
    for i, kind in enumerate(robot.joint_kinds):
        link = np.linalg.inv(dh[i]) @ dh[i + 1]
        row = _mdh_row(link)
        _check(dh_link(*row, MATRIX), link, robot, f"joint {robot.joint_names[i]!r}")
        rows.append(row)
        correction = np.linalg.inv(dh[i + 1]) @ aligned[i]
        if kind == "prismatic":  # the joint moves along z: any shift commutes with it
            _check(correction[:3, 2], np.eye(3)[2], robot, f"joint {robot.joint_names[i]!r}")
        else:  # about z through the origin: a rotation about z and a shift along it
            expected = correction.copy()
            expected[:3, :3], expected[:2, 3] = _rz(correction), 0.0
            _check(correction, expected, robot, f"joint {robot.joint_names[i]!r}")
        corrections.append(correction)
    alpha, a, theta, d = (np.array(column) for column in zip(*rows, strict=True))
    return SerialDH(
        alpha,
        a,
        theta,
        d,
        tuple(robot.joint_kinds),
        dh[0],
        np.linalg.inv(dh[-1]) @ tool,
        tuple(corrections),
    )


def _rz(transform: np.ndarray) -> np.ndarray:
    """(3, 3) the rotation about z nearest the transform's (its angle from the first column)."""
    angle = np.arctan2(transform[1, 0], transform[0, 0])
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def aligned_links_from_dh(
    table: SerialDH, offsets: np.ndarray, tool_in_last: np.ndarray
) -> tuple[list[np.ndarray], np.ndarray]:
    """The robot's aligned links (n (4, 4), for ``model_with_links``) for these offsets.

    Link i is ``inv(C_{i-1}) · MDH_i(offsets, q = 0) · C_i`` with C_i = ``aligned_in_dh[i]``
    (C_0: the base frame in D-H frame 0); the joint motion commutes with every C_i, so the
    aligned chain equals the D-H chain at every q.

    Args:
        table: the derived table.
        offsets: (4n,) D-H offsets, rad and m.
        tool_in_last: (4, 4) the measured point's frame in D-H frame n.

    Returns:
        The n links and the measured point's frame in the last aligned frame.
    """
    corrections: Sequence[np.ndarray] = (np.linalg.inv(table.dh0_in_base), *table.aligned_in_dh)
    links = dh_links(table, offsets, np.zeros(table.n_joints), MATRIX)
    out = [
        np.linalg.inv(corrections[i]) @ links[i][0] @ corrections[i + 1]
        for i in range(table.n_joints)
    ]
    return out, np.linalg.inv(corrections[-1]) @ tool_in_last
