"""Any serial arm from its URDF: the measured chain named, the other joints locked.

A robot description with a ``[chain]`` table instead of a ``[dh]`` table::

    name = "tiago"
    urdf = "example-robot-data:tiago_no_hand"
    base_frame = "base_footprint"        # positions are in this frame (fixed to the universe)
    tool_frame = "wrist_ft_tool_link"    # on the last joint of the chain
    [chain]
    joints = ["torso_lift_joint", "arm_1_joint", ...]   # the measured chain, base to tool
    locked = { head_1_joint = 0.0 }                     # other joints: these values, else neutral
    limit_margin = 0.005                                # widen the URDF joint limits (rad or m)
    [limits]                                            # optional: sampling limits (rad or m)
    lower = [...]
    upper = [...]

The URDF's other joints are locked with ``pinocchio.buildReducedModel``. Revolute and
prismatic joints about any axis, any number of them. Each joint frame is seen through an
*aligned* frame whose z axis is the joint axis, so that every link of the chain reads
``link_i · motion_z(q_i)`` (a rotation about z, or a translation along it): the form the
calibration models of :mod:`study.models` build on. ``dh_to_joint[i]`` is the URDF joint
frame seen from aligned frame i (a pure rotation), as :class:`~study.kinematics.Robot`'s
D-H frames.

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> robot = load_robot("tiago")
    >>> robot.n_joints, robot.joint_kinds[:2], robot.joint_names[-1]
    (8, ('prismatic', 'revolute'), 'arm_7_joint')
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from study.errors import ConfigError, RobotError
from study.validation import check_keys, check_type

from ._urdf import check_urdf
from ._workcell import Workcell, read_workcell

_SPEC_KEYS = {
    "name",
    "urdf",
    "base_frame",
    "tool_frame",
    "chain",
    "limits",
    "description",
    "payload",
    "workcell",
}
#: Links between consecutive aligned frames are checked against Pinocchio to this, m.
SERIAL_CHAIN_TOL_M = 1e-9


@dataclass(frozen=True)
class SerialSpec:
    """What a ``robots/*.toml`` file with a ``[chain]`` table says, validated."""

    name: str
    urdf_path: Path
    package_dirs: tuple[Path, ...]
    base_frame: str
    tool_frame: str
    joints: tuple[str, ...]
    locked: dict[str, float]
    lower: np.ndarray | None
    upper: np.ndarray | None
    source: Path
    limit_margin: float = 0.0
    #: (3,) the payload's centre of mass in the tool frame, m (``[payload]``), or None.
    payload_com_in_tool_m: np.ndarray | None = None
    #: The ``[workcell]`` (mounting plane, tracker), or None.
    workcell: Workcell | None = None


def limits_table(raw: dict, where: str, n: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    limits = raw.get("limits")
    if limits is None:
        return None, None
    if not isinstance(limits, dict):
        raise ConfigError(f"{where}: [limits] must be a table with lower and upper")
    check_keys(limits, {"lower", "upper"}, f"{where} [limits]")
    out = []
    for key in ("lower", "upper"):
        value = limits.get(key)
        if not isinstance(value, list) or len(value) != n:
            raise ConfigError(f"{where} [limits]: key {key!r} must be a list of {n} numbers")
        out.append(np.array(value, dtype=float))
    if np.any(out[0] >= out[1]):
        raise ConfigError(f"{where} [limits]: lower must be below upper for every joint")
    return out[0], out[1]


def read_serial_spec(
    path: Path, raw: dict, locate: Any, payload_com: np.ndarray | None = None
) -> SerialSpec:
    """Validate the TOML table ``raw`` of ``path`` (a description with ``[chain]``).

    ``locate(urdf_value, path)`` gives the URDF's path and package folders;
    ``payload_com`` is the ``[payload]`` table's centre of mass (3,), m, read by the caller.
    """
    where = str(path)
    check_keys(raw, _SPEC_KEYS, where)
    for key in ("name", "urdf", "base_frame", "tool_frame"):
        check_type(key, raw.get(key), str, where)
    table = raw.get("chain")
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: [chain] must be a table with joints = [...]")
    check_keys(table, {"joints", "locked", "limit_margin"}, f"{where} [chain]")
    margin = table.get("limit_margin", 0.0)
    if not isinstance(margin, (int, float)) or isinstance(margin, bool) or not 0 <= margin < 0.1:
        raise ConfigError(f"{where} [chain]: key 'limit_margin' must be a number in [0, 0.1)")
    joints = table.get("joints")
    if not isinstance(joints, list) or not joints or not all(isinstance(j, str) for j in joints):
        raise ConfigError(f"{where} [chain]: key 'joints' must be a non-empty list of joint names")
    locked = table.get("locked", {})
    if not isinstance(locked, dict) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in locked.values()
    ):
        raise ConfigError(f"{where} [chain]: key 'locked' must be a table of joint = value")
    lower, upper = limits_table(raw, where, len(joints))
    urdf_path, package_dirs = locate(raw["urdf"], path)
    return SerialSpec(
        raw["name"],
        urdf_path,
        package_dirs,
        raw["base_frame"],
        raw["tool_frame"],
        tuple(joints),
        {k: float(v) for k, v in locked.items()},
        lower,
        upper,
        path,
        float(margin),
        payload_com,
        read_workcell(raw, path),
    )


def is_serial_description(path: Path) -> bool:
    """Whether the robot description at ``path`` names its chain (``[chain]``) rather than D-H."""
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from None
    return "chain" in raw


def _reduced_model(spec: SerialSpec) -> pin.Model:
    """The URDF's model with every joint outside the chain locked."""
    try:
        full = pin.buildModelFromUrdf(str(spec.urdf_path))
    except (RuntimeError, ValueError) as error:
        raise RobotError(f"{spec.urdf_path}: Pinocchio cannot read this URDF: {error}") from None
    names = list(full.names)
    for joint in list(spec.joints) + list(spec.locked):
        if joint not in names:
            raise RobotError(
                f"{spec.source}: joint {joint!r} is not in {spec.urdf_path.name}; "
                f"joints are {', '.join(names[1:])}"
            )
    q_lock = pin.neutral(full)
    for joint, value in spec.locked.items():
        jid = full.getJointId(joint)
        if full.joints[jid].nq != 1:
            raise RobotError(f"{spec.source}: locked joint {joint!r} has nq != 1")
        q_lock[full.joints[jid].idx_q] = value
    lock = [i for i in range(1, full.njoints) if names[i] not in spec.joints]
    reduced = pin.buildReducedModel(full, lock, q_lock)
    # Real encoders read a little past the URDF limits: widen them by the margin asked.
    reduced.lowerPositionLimit = reduced.lowerPositionLimit - spec.limit_margin
    reduced.upperPositionLimit = reduced.upperPositionLimit + spec.limit_margin
    return reduced


def _axis_and_kind(model: pin.Model, i: int, where: str) -> tuple[np.ndarray, str]:
    """The unit axis (3,) of joint i in its own frame, and ``"revolute"`` or ``"prismatic"``."""
    joint = model.joints[i]
    short = joint.shortname()
    if joint.nq != 1 or "RUB" in short or not ("R" in short or "P" in short):
        raise RobotError(
            f"{where}: joint {model.names[i]!r} ({short}) is not a revolute or prismatic joint"
        )
    data = joint.createData()
    joint.calc(data, np.zeros(1))
    subspace = np.asarray(data.S).reshape(6)  # (linear, angular): the motion for qdot = 1
    linear, angular = subspace[:3], subspace[3:]
    if np.linalg.norm(angular) > 0.5:
        return angular / np.linalg.norm(angular), "revolute"
    return linear / np.linalg.norm(linear), "prismatic"


def _aligning_rotation(axis: np.ndarray) -> np.ndarray:
    """(4, 4) a rotation R with R · z = axis (identity for z, exact signs for ±x, ±y)."""
    z = np.array([0.0, 0.0, 1.0])
    out = np.eye(4)
    cross = np.cross(z, axis)
    if np.linalg.norm(cross) < 1e-12:
        if axis[2] < 0:
            out[:3, :3] = np.diag([1.0, -1.0, -1.0])
        return out
    angle = np.arccos(np.clip(axis @ z, -1.0, 1.0))
    out[:3, :3] = pin.exp3(cross / np.linalg.norm(cross) * angle)
    return out


def _frame_id(model: pin.Model, name: str) -> int:
    """The frame ``name``; where a fixed joint and its child link share the name, the link's."""
    matches = [i for i, frame in enumerate(model.frames) if frame.name == name]
    bodies = [i for i in matches if model.frames[i].type == pin.FrameType.BODY]
    return (bodies or matches)[0]


def _se3(matrix: np.ndarray) -> pin.SE3:
    return pin.SE3(np.ascontiguousarray(matrix[:3, :3]), np.ascontiguousarray(matrix[:3, 3]))


class SerialRobot:
    """A serial arm of any length from its URDF, the rest of the robot locked.

    Offers what the calibration needs of a :class:`~study.kinematics.Robot`: the reduced
    Pinocchio ``model``, ``tool_pose``, ``tool_position``, ``sample_configurations``,
    the sampling limits, ``joint_names``, ``tool_in_flange`` (the tool frame in the last
    aligned frame), ``reach_m`` and ``model_with_links``. There is no typed D-H table
    (``dh`` is None; :func:`~study.kinematics.dh_from_chain` derives one). Positions in m in ``base_frame``; revolute joints in rad,
    prismatic ones in m.

    Args:
        spec: the validated description (:func:`read_serial_spec`).

    Raises:
        RobotError: a joint or frame is missing, a joint is neither revolute nor
            prismatic, the chain is not serial, or the tool is not on its last joint.
    """

    dh = None
    is_serial = True
    #: Whether the robot has collision meshes (its URDF's): self-collision, plane, sight.
    has_collision_model: bool = True

    def __init__(self, spec: SerialSpec):
        self.spec, self.name = spec, spec.name
        self.workcell: Workcell | None = spec.workcell
        model = self.model = self._build_model()
        where = str(spec.source)
        if tuple(model.names[1:]) != spec.joints or any(
            model.parents[i] != i - 1 for i in range(1, model.njoints)
        ):
            raise RobotError(
                f"{where} [chain]: joints {', '.join(spec.joints)} are not a serial chain in "
                f"this order from the base (the reduced model has {', '.join(model.names[1:])})"
            )
        for key in ("base_frame", "tool_frame"):
            if not model.existFrame(getattr(spec, key)):
                raise RobotError(f"{where}: key {key!r}: frame {getattr(spec, key)!r} not found")
        base_id, self.tool_frame_id = (
            _frame_id(model, spec.base_frame),
            _frame_id(model, spec.tool_frame),
        )
        if model.frames[base_id].parentJoint != 0:
            raise RobotError(f"{where}: base frame {spec.base_frame!r} moves with a chain joint")
        self.n_joints = model.njoints - 1
        if model.frames[self.tool_frame_id].parentJoint != self.n_joints:
            raise RobotError(f"{where}: tool frame {spec.tool_frame!r} is not on the last joint")
        self.base_frame, self.tool_frame = spec.base_frame, spec.tool_frame
        self.joint_names = list(spec.joints)
        axes = [_axis_and_kind(model, i, where) for i in range(1, model.njoints)]
        self.joint_kinds = tuple(kind for _, kind in axes)
        self.data = model.createData()
        pin.framesForwardKinematics(model, self.data, pin.neutral(model))
        self.base_in_world = self.data.oMf[base_id].homogeneous
        align = [_aligning_rotation(axis) for axis, _ in axes]
        self.dh_to_joint = [np.linalg.inv(r) for r in align]
        self.tool_in_flange = align[-1].T @ model.frames[self.tool_frame_id].placement.homogeneous
        self.lower_rad = np.array(model.lowerPositionLimit) if spec.lower is None else spec.lower
        self.upper_rad = np.array(model.upperPositionLimit) if spec.upper is None else spec.upper

    def _build_model(self) -> pin.Model:
        """The chain's Pinocchio model: the URDF's, every other joint locked."""
        check_urdf(self.spec.urdf_path, self.spec.package_dirs)
        return _reduced_model(self.spec)

    @cached_property
    def nominal_links(self) -> list[np.ndarray]:
        """The n links (4, 4): aligned frame i-1 (the base frame for i = 1) to aligned frame i at q = 0."""
        links, parent = [], self.base_in_world
        for i in range(self.n_joints):
            placement = self.model.jointPlacements[i + 1].homogeneous
            links.append(np.linalg.inv(parent) @ placement @ np.linalg.inv(self.dh_to_joint[i]))
            parent = np.linalg.inv(self.dh_to_joint[i])
        return links

    @cached_property
    def reach_m(self) -> float:
        """An upper bound of the distance from the base origin to the tool at q in the limits, m."""
        lengths = [np.linalg.norm(link[:3, 3]) for link in self.nominal_links]
        strokes = [
            max(abs(lo), abs(hi))
            for lo, hi, kind in zip(self.lower_rad, self.upper_rad, self.joint_kinds, strict=True)
            if kind == "prismatic"
        ]
        return float(sum(lengths) + sum(strokes) + np.linalg.norm(self.tool_in_flange[:3, 3]))

    def model_with_links(
        self, links: list[np.ndarray], tool_in_flange: np.ndarray | None = None
    ) -> pin.Model:
        """A copy of the reduced model whose joints realise the given chain exactly.

        Args:
            links: n (4, 4) transforms, aligned frame i-1 to aligned frame i at q = 0,
                each followed by the joint's motion along its own z axis.
            tool_in_flange: (4, 4) tool frame in the last aligned frame (default: the URDF's).

        Returns:
            The new model.
        """
        model = pin.Model(self.model)
        parent = self.base_in_world
        for i in range(self.n_joints):
            model.jointPlacements[i + 1] = _se3(parent @ links[i] @ self.dh_to_joint[i])
            parent = np.linalg.inv(self.dh_to_joint[i])
        if tool_in_flange is not None:
            frame = model.frames[self.tool_frame_id]
            frame.placement = _se3(np.linalg.inv(self.dh_to_joint[-1]) @ tool_in_flange)
            model.frames[self.tool_frame_id] = frame
        return model

    def tool_pose(self, q: np.ndarray, model: pin.Model | None = None) -> np.ndarray:
        """Pose of the tool frame in the base frame, by Pinocchio.

        Args:
            q: shape (n,) or (N, n), rad (m for prismatic joints).
            model: a model from :meth:`model_with_links` (default: the nominal one).

        Returns:
            Shape (4, 4) or (N, 4, 4), translations in m.
        """
        model = self.model if model is None else model
        data = self.data if model is self.model else model.createData()
        q = np.asarray(q, dtype=float)
        world_in_base = np.linalg.inv(self.base_in_world)
        poses = []
        for qi in np.atleast_2d(q):
            pin.forwardKinematics(model, data, qi)
            frame = pin.updateFramePlacement(model, data, self.tool_frame_id)
            poses.append(world_in_base @ frame.homogeneous)
        out = np.array(poses)
        return out[0] if q.ndim == 1 else out

    def tool_position(self, q: np.ndarray, model: pin.Model | None = None) -> np.ndarray:
        """Tool position in the base frame, m: shape (3,) for q (n,), (N, 3) for (N, n)."""
        return self.tool_pose(q, model)[..., :3, 3]

    def sample_configurations(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Shape (n, n_joints): configurations drawn uniformly within the sampling limits."""
        return rng.uniform(self.lower_rad, self.upper_rad, size=(n, self.n_joints))
