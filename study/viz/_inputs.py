"""What a scene shows: robot postures and tool frames, and the checks of write_scene's inputs."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pinocchio as pin
    from numpy.typing import ArrayLike

    from study.kinematics import Robot

import re
from dataclasses import dataclass

import numpy as np

NOMINAL_COLOR, CALIBRATED_COLOR, TRUE_COLOR = 0xF0F0F0, 0x30C0E0, 0xE05020


@dataclass(frozen=True)
class SceneRobot:
    """One robot posture to draw.

    Attributes:
        label: shown in the legend and as the tree node ``robots/<label>``, e.g.
            ``"A (compensated)"``.
        q: joint angles, shape (6,), rad.
    """

    label: str
    q: np.ndarray


@dataclass(frozen=True)
class SceneFrame:
    """A tool frame to draw as a small RGB triad, node ``frames/<label>``.

    Attributes:
        label: ``"nominal"``, ``"calibrated"``, ``"true"``...
        pose_in_base: the frame in the robot's base frame, shape (4, 4), m.
        color: 0xRRGGBB of the sphere at the frame's origin (and of its legend entry).
    """

    label: str
    pose_in_base: np.ndarray
    color: int


@dataclass(frozen=True)
class SceneMarker:
    """A fitted marker (``--tool-point unknown``): a point on the tool, drawn to scale.

    It is drawn as a sphere on a stem from the tool frame's origin, node
    ``markers/<label>``: where the marker sits on the tool, not an error.

    Attributes:
        label: shown as the tree node, e.g. ``"A marker"``.
        point_m: the marker in the base frame, shape (3,), m.
        tool_origin_m: the origin of the tool frame it is fixed to, base frame (3,), m.
    """

    label: str
    point_m: np.ndarray
    tool_origin_m: np.ndarray


def tool_marker(
    robot: Robot, calibrated_model: pin.Model, label: str, q: np.ndarray
) -> SceneMarker:
    """The fitted marker at ``q``: the calibrated model's measured point, on the nominal tool.

    The calibrated model's tool frame is the measured point (the marker); the stem starts
    at the nominal tool frame's origin at the same ``q``. (The fitted marker's offset
    along the last joint's axis is not told apart from that joint's ``d`` offset: only
    the point as a whole is meaningful.)
    """
    point = robot.tool_pose(q, model=calibrated_model)[:3, 3]
    return SceneMarker(label, point, robot.tool_pose(q)[:3, 3])


def compensated_posture(
    robot: Robot, calibrated_model: pin.Model, name: str, q: np.ndarray
) -> tuple[SceneRobot, list[SceneFrame]]:
    """The robot at target ``name`` at its compensated joint angles, and two tool frames.

    Args:
        robot: a :class:`study.kinematics.Robot`.
        calibrated_model: the calibrated Pinocchio model.
        name: the target's name, e.g. ``"A"``.
        q: the compensated joint angles, shape (6,), rad.

    Returns:
        ``(SceneRobot, [SceneFrame nominal, SceneFrame calibrated])``.
    """
    return SceneRobot(f"{name} (compensated)", q), [
        SceneFrame(f"{name} nominal", robot.tool_pose(q), NOMINAL_COLOR),
        SceneFrame(
            f"{name} calibrated", robot.tool_pose(q, model=calibrated_model), CALIBRATED_COLOR
        ),
    ]


def checked_points(name: str, value: ArrayLike | None, n: int | None = None) -> np.ndarray | None:
    """``value`` as a finite array of shape (n, 3) (any length if ``n`` is None), or None.

    Raises:
        ValueError: naming ``name``, for a wrong shape or a non-finite value.
    """
    if value is None:
        return None
    array = np.asarray(value, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3 or (n is not None and len(array) != n):
        want = f"({n}, 3)" if n is not None else "(K, 3)"
        raise ValueError(f"{name}: expected shape {want}, found {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    return array


def node_names(labels: list[str]) -> list[str]:
    """Tree node names of ``labels``: no slash or control character, each one unique."""
    names: list[str] = []
    for label in labels:
        base = re.sub(r"[/\x00-\x1f]+", "_", label).strip() or "unnamed"
        name, k = base, 2
        while name in names:
            name, k = f"{base} ({k})", k + 1
        names.append(name)
    return names


def to_world(base_in_world: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points (N, 3) in the base frame, m, in the world frame: ``base_in_world @ p``."""
    return points @ base_in_world[:3, :3].T + base_in_world[:3, 3]


def check_postures(
    robot: Robot, postures: list[SceneRobot], frames: list[SceneFrame], markers=()
) -> None:
    """Refuse a posture that is not ``robot.model.nq`` finite angles, or a non-finite frame or marker.

    Raises:
        ValueError: naming the posture, frame or marker.
    """
    for posture in postures:
        q = np.asarray(posture.q, dtype=float)
        if q.shape != (robot.model.nq,) or not np.all(np.isfinite(q)):
            raise ValueError(
                f"posture {posture.label!r}: q must be {robot.model.nq} finite angles, found {q!r}"
            )
    for frame in frames:
        pose = np.asarray(frame.pose_in_base, dtype=float)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise ValueError(f"frame {frame.label!r}: pose_in_base must be a finite (4, 4) matrix")
    for marker in markers:
        ends = np.array([marker.point_m, marker.tool_origin_m], dtype=float)
        if ends.shape != (2, 3) or not np.all(np.isfinite(ends)):
            raise ValueError(
                f"marker {marker.label!r}: point_m and tool_origin_m must be finite (3,)"
            )


def check_points(
    targets_m: ArrayLike | None,
    reached_m: ArrayLike | None,
    magnify: float,
    points_m: ArrayLike | None,
    point_colors: ArrayLike | None,
) -> tuple[np.ndarray | None, ...]:
    """The targets, reached positions, points and their colours as arrays, checked.

    Returns:
        ``(targets, reached, points, colors)``: shapes (K, 3), (K, 3), (N, 3), (N, 3),
        each None where not given.

    Raises:
        ValueError: a wrong shape, a non-finite value, a colour outside [0, 1], a
            ``magnify`` that is not > 0, or ``reached_m`` (``point_colors``) without
            ``targets_m`` (``points_m``).
    """
    targets = checked_points("targets_m", targets_m)
    reached = checked_points("reached_m", reached_m, None if targets is None else len(targets))
    if reached is not None and targets is None:
        raise ValueError("reached_m needs targets_m")
    if not (np.isfinite(magnify) and magnify > 0):
        raise ValueError(f"magnify must be a positive number, found {magnify!r}")
    points = checked_points("points_m", points_m)
    colors = None
    if point_colors is not None:
        if points is None:
            raise ValueError("point_colors needs points_m")
        colors = checked_points("point_colors", point_colors, len(points))
        if np.any(colors < 0) or np.any(colors > 1):
            raise ValueError("point_colors must be RGB values in [0, 1]")
    return targets, reached, points, colors
