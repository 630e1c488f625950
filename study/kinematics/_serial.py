"""Robot descriptions: the chain a ``robots/*.toml`` file names, validated, and its model.

Every arm is one kinematic chain (:class:`~study.kinematics.Robot`). A description names it
in one of three ways:

- ``[chain]``: the measured joints of a URDF, the others locked::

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

- a URDF whose joints are all the chain, with a typed ``[dh]`` table (the UR files,
  :func:`~study.kinematics.read_spec`): the table is a check only, the D-H table the robot
  uses is derived from the URDF (:func:`~study.kinematics.dh_from_chain`);
- ``[dh_table]``: a D-H table of any length, the model built in code
  (:mod:`study.kinematics._dhtable`).

The URDF's other joints are locked with ``pinocchio.buildReducedModel``. Revolute and
prismatic joints about any axis, any number of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from study.errors import ConfigError, RobotError
from study.validation import check_keys, check_type

from ._dh import DHTable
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
class RobotSpec:
    """What a robot description with a URDF says (``[chain]`` or ``[dh]``), validated.

    Attributes:
        joints: the chain's joints, base to tool; None: every joint of the URDF.
        locked: the other joints' values.
        lower, upper: (n,) sampling limits (None: the URDF's).
        dh_check: a typed ``[dh]`` table the derived D-H table must reproduce, or None.
    """

    name: str
    urdf_path: Path
    package_dirs: tuple[Path, ...]
    base_frame: str
    tool_frame: str
    joints: tuple[str, ...] | None
    locked: dict[str, float]
    lower: np.ndarray | None
    upper: np.ndarray | None
    source: Path
    limit_margin: float = 0.0
    #: (3,) the payload's centre of mass in the tool frame, m (``[payload]``), or None.
    payload_com_in_tool_m: np.ndarray | None = None
    dh_check: DHTable | None = None
    #: The ``[workcell]`` (mounting plane, tracker), or None.
    workcell: Workcell | None = None


#: The former name of :class:`RobotSpec` (a ``[chain]`` description).
SerialSpec = RobotSpec


@dataclass(frozen=True)
class TableSpec:
    """What a ``robots/*.toml`` file with a ``[dh_table]`` says, validated.

    Attributes:
        alpha_rad, a_m, theta_rad, d_m: (n,) the table's columns, rows i = 1..n.
        convention: ``"standard"`` or ``"modified"``.
        kinds: n of ``"revolute"`` or ``"prismatic"``.
        joints: the n joint names.
        base_transform: (4, 4) D-H frame 0 in the base frame.
        tool_transform: (4, 4) the tool frame in the last D-H frame.
        lower, upper: (n,) the joint limits, rad (m for a prismatic joint).
    """

    name: str
    base_frame: str
    tool_frame: str
    convention: str
    alpha_rad: np.ndarray
    a_m: np.ndarray
    theta_rad: np.ndarray
    d_m: np.ndarray
    kinds: tuple[str, ...]
    joints: tuple[str, ...]
    base_transform: np.ndarray
    tool_transform: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    source: Path
    payload_com_in_tool_m: np.ndarray | None = None
    limit_margin: float = 0.0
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
) -> RobotSpec:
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
    return RobotSpec(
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
        workcell=read_workcell(raw, path),
    )


def urdf_model(spec: RobotSpec) -> pin.Model:
    """The URDF's model with every joint outside the chain locked (the URDF's own if none)."""
    check_urdf(spec.urdf_path, spec.package_dirs)
    try:
        full = pin.buildModelFromUrdf(str(spec.urdf_path))
    except (RuntimeError, ValueError) as error:
        raise RobotError(f"{spec.urdf_path}: Pinocchio cannot read this URDF: {error}") from None
    names = list(full.names)
    if spec.joints is None and not spec.locked and spec.limit_margin == 0.0:
        return full
    chain = names[1:] if spec.joints is None else list(spec.joints)
    for joint in chain + list(spec.locked):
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
    lock = [i for i in range(1, full.njoints) if names[i] not in chain]
    # nothing to lock: the URDF's own model (buildReducedModel would re-sum the fixed
    # links' inertias in another order, one ulp off the typed robot's)
    reduced = pin.Model(full) if not lock else pin.buildReducedModel(full, lock, q_lock)
    # Real encoders read a little past the URDF limits: widen them by the margin asked.
    reduced.lowerPositionLimit = reduced.lowerPositionLimit - spec.limit_margin
    reduced.upperPositionLimit = reduced.upperPositionLimit + spec.limit_margin
    return reduced


def axis_and_kind(model: pin.Model, i: int, where: str) -> tuple[np.ndarray, str]:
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


def aligning_rotation(axis: np.ndarray) -> np.ndarray:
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


def frame_id(model: pin.Model, name: str) -> int:
    """The frame ``name``; where a fixed joint and its child link share the name, the link's."""
    matches = [i for i, frame in enumerate(model.frames) if frame.name == name]
    bodies = [i for i in matches if model.frames[i].type == pin.FrameType.BODY]
    return (bodies or matches)[0]
