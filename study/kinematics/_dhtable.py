"""A serial arm from its D-H table alone: the Pinocchio model built in code, no URDF.

A robot description with a ``[dh_table]`` table (any number of rows)::

    name = "wam"
    base_frame = "base"                  # optional (default "base"): D-H frame 0's parent
    tool_frame = "tool"                  # optional (default "tool"): on the last joint
    [dh_table]
    convention = "standard"              # or "modified"
    alpha_rad = [...]                    # one value per joint, rows i = 1..n
    a_m = [...]
    theta_rad = [...]                    # the joint offsets (q = 0 reads theta_i)
    d_m = [...]
    kinds = ["revolute", ...]            # optional (default all revolute); or "prismatic"
    joints = ["joint_1", ...]            # optional joint names (default joint_1..joint_n)
    base_xyz_m = [0, 0, 0]               # optional: D-H frame 0 in the base frame
    base_rpy_rad = [0, 0, 0]
    tool_xyz_m = [0, 0, 0]               # optional: the tool frame in the last D-H frame
    tool_rpy_rad = [0, 0, 0]
    [limits]                             # required: the joint limits (rad, m if prismatic)
    lower = [...]
    upper = [...]

Row i of a **standard** table is ``Rz(theta_i + q_i) Dz(d_i) Dx(a_i) Rx(alpha_i)`` (frame
i-1 to frame i, joint i moving about z_{i-1}); of a **modified** (Craig) one
``Rx(alpha_{i-1}) Dx(a_{i-1}) Rz(theta_i + q_i) Dz(d_i)`` (frame i-1 to frame i, joint i
about z_i). A prismatic joint adds q_i to d_i instead. Either way joint i of the model
sits on its axis with its z axis along it (the frame ``Rz(theta_i) Dz(d_i)`` reaches),
so the model is a :class:`~study.kinematics.SerialRobot` whose aligned frames are the
joint frames: every calibration model of a serial arm applies. The links carry no
inertias and the robot has no collision model (:class:`TableRobot`).

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> wam = load_robot("wam")
    >>> wam.n_joints, wam.convention, wam.joint_names[0]
    (7, 'standard', 'joint_1')
    >>> wam.tool_position(np.zeros(7)).round(4).tolist()
    [0.0, 0.0, 0.91]
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from study.errors import ConfigError
from study.validation import Field, check_keys, check_type, check_value

from ._serial import SerialRobot, limits_table
from ._workcell import Workcell, read_workcell

CONVENTIONS = ("standard", "modified")
JOINT_KINDS = ("revolute", "prismatic")
_SPEC_KEYS = {
    "name",
    "description",
    "base_frame",
    "tool_frame",
    "dh_table",
    "limits",
    "payload",
    "workcell",
}
_TABLE_KEYS = {
    "convention",
    "alpha_rad",
    "a_m",
    "theta_rad",
    "d_m",
    "kinds",
    "joints",
    "base_xyz_m",
    "base_rpy_rad",
    "tool_xyz_m",
    "tool_rpy_rad",
}
_COLUMNS = ("alpha_rad", "a_m", "theta_rad", "d_m")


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
    workcell: Workcell | None = None


def is_table_description(raw: dict) -> bool:
    """Whether a robot description (its TOML table) gives a ``[dh_table]``."""
    return "dh_table" in raw


def _numbers(table: dict, key: str, where: str, n: int | None) -> np.ndarray:
    value = table.get(key)
    if (
        not isinstance(value, list)
        or (n is not None and len(value) != n)
        or not value
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        or not np.all(np.isfinite(value))
    ):
        size = "a non-empty list of" if n is None else f"a list of {n}"
        raise ConfigError(f"{where}: key {key!r} must be {size} finite numbers, found {value!r}")
    return np.array(value, dtype=float)


def _strings(table: dict, key: str, where: str, n: int, default: list[str]) -> tuple[str, ...]:
    value = table.get(key, default)
    if not isinstance(value, list) or len(value) != n or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"{where}: key {key!r} must be a list of {n} strings, found {value!r}")
    return tuple(value)


def _transform(table: dict, prefix: str, where: str) -> np.ndarray:
    """(4, 4) from the optional ``<prefix>_xyz_m`` and ``<prefix>_rpy_rad`` (default identity)."""
    out = np.eye(4)
    if f"{prefix}_xyz_m" in table:
        out[:3, 3] = _numbers(table, f"{prefix}_xyz_m", where, 3)
    if f"{prefix}_rpy_rad" in table:
        out[:3, :3] = pin.rpy.rpyToMatrix(*_numbers(table, f"{prefix}_rpy_rad", where, 3))
    return out


def read_table_spec(path: Path, raw: dict, payload_com: np.ndarray | None = None) -> TableSpec:
    """Validate the TOML table ``raw`` of ``path``, a description with ``[dh_table]``.

    ``payload_com`` is the ``[payload]`` table's centre of mass (3,), m, read by the caller.

    Raises:
        ConfigError: an unknown key (with a did-you-mean), a missing or malformed value,
            columns of different lengths, limits not increasing.
    """
    where = str(path)
    check_keys(raw, _SPEC_KEYS, where)
    check_type("name", raw.get("name"), str, where)
    for key in ("base_frame", "tool_frame"):
        check_type(key, raw.get(key, "base"), str, where)
    table = raw["dh_table"]
    section = f"{where} [dh_table]"
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: key 'dh_table' must be a table [dh_table]")
    check_keys(table, _TABLE_KEYS, section)
    check_value("convention", table.get("convention"), Field(str, choices=CONVENTIONS), section)
    n = len(_numbers(table, "alpha_rad", section, None))
    columns = [_numbers(table, key, section, n) for key in _COLUMNS]
    kinds = _strings(table, "kinds", section, n, ["revolute"] * n)
    for kind in kinds:
        check_value("kinds", kind, Field(str, choices=JOINT_KINDS), section)
    joints = _strings(table, "joints", section, n, [f"joint_{i}" for i in range(1, n + 1)])
    if len(set(joints)) != n:
        raise ConfigError(f"{section}: key 'joints': the names must differ, found {list(joints)}")
    lower, upper = limits_table(raw, where, n)
    if lower is None or upper is None:
        raise ConfigError(f"{where}: [limits] with lower and upper is required for a D-H table")
    return TableSpec(
        raw["name"],
        raw.get("base_frame", "base"),
        raw.get("tool_frame", "tool"),
        table["convention"],
        columns[0],
        columns[1],
        columns[2],
        columns[3],
        kinds,
        joints,
        _transform(table, "base", section),
        _transform(table, "tool", section),
        lower,
        upper,
        path,
        payload_com,
        workcell=read_workcell(raw, path),
    )


def _rz_dz(theta: float, d: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, d], [0.0, 0.0, 0.0, 1.0]])


def _rx_dx(alpha: float, a: float) -> np.ndarray:
    c, s = np.cos(alpha), np.sin(alpha)
    return np.array([[1.0, 0.0, 0.0, a], [0.0, c, -s, 0.0], [0.0, s, c, 0.0], [0.0, 0.0, 0.0, 1.0]])


def joint_placements(spec: TableSpec) -> tuple[list[np.ndarray], np.ndarray]:
    """The n joint placements (4, 4) in their parents' frames, and the tool frame (4, 4).

    The first placement is in the base frame, the tool in the last joint's frame (module
    docstring).
    """
    n = len(spec.kinds)
    rows = list(zip(spec.alpha_rad, spec.a_m, spec.theta_rad, spec.d_m, strict=True))
    out, parent = [], spec.base_transform
    for i, (alpha, a, theta, d) in enumerate(rows):
        if spec.convention == "modified":
            out.append(parent @ _rx_dx(alpha, a) @ _rz_dz(theta, d))
            parent = np.eye(4)
        else:  # standard: the joint's own Rz(theta) Dz(d), then row i's Dx(a) Rx(alpha)
            out.append(parent @ _rz_dz(theta, d))
            parent = _rx_dx(alpha, a)
        if i == n - 1:
            return out, parent @ spec.tool_transform
    raise ConfigError(f"{spec.source} [dh_table]: no rows")  # pragma: no cover - n >= 1


def _se3(matrix: np.ndarray) -> pin.SE3:
    return pin.SE3(np.ascontiguousarray(matrix[:3, :3]), np.ascontiguousarray(matrix[:3, 3]))


def link_names(spec: TableSpec) -> list[str]:
    """The body names: the base frame's, then ``link_1`` .. ``link_n``."""
    return [spec.base_frame] + [f"link_{i}" for i in range(1, len(spec.kinds) + 1)]


def table_model(spec: TableSpec) -> pin.Model:
    """The Pinocchio model of the table: revolute-Z or prismatic-Z joints, massless links.

    Frames: the base frame on the universe (identity), a body ``link_i`` on each joint, the
    tool frame on the last.
    """
    model = pin.Model()
    model.name = spec.name
    links = link_names(spec)
    model.addFrame(pin.Frame(links[0], 0, 0, pin.SE3.Identity(), pin.FrameType.BODY))
    placements, tool = joint_placements(spec)
    margin = spec.limit_margin
    for i, (name, kind) in enumerate(zip(spec.joints, spec.kinds, strict=True)):
        joint = pin.JointModelRZ() if kind == "revolute" else pin.JointModelPZ()
        big = np.full(1, 1e3)
        jid = model.addJoint(
            i,
            joint,
            _se3(placements[i]),
            name,
            big,
            big,
            np.array([spec.lower[i] - margin]),
            np.array([spec.upper[i] + margin]),
        )
        model.appendBodyToJoint(jid, pin.Inertia.Zero(), pin.SE3.Identity())
        model.addBodyFrame(links[i + 1], jid, pin.SE3.Identity(), len(model.frames) - 1)
    model.addFrame(
        pin.Frame(
            spec.tool_frame, len(spec.kinds), len(model.frames) - 1, _se3(tool), pin.FrameType.BODY
        )
    )
    return model


class TableRobot(SerialRobot):
    """A serial arm built from its D-H table (module docstring); no URDF, no collision model.

    Everything a :class:`~study.kinematics.SerialRobot` offers, and the table it was built
    from (``spec``, ``convention``). Its type declares what it lacks: no inertias (the
    compliance model refuses it) and no collision meshes (self-collision is not checked).

    Args:
        spec: the validated description (:func:`read_table_spec`).
    """

    has_collision_model = False

    def __init__(self, spec: TableSpec):
        self.convention = spec.convention
        super().__init__(spec)  # type: ignore[arg-type]

    def _build_model(self) -> pin.Model:
        return table_model(self.spec)  # type: ignore[arg-type]


def table_urdf(robot: TableRobot, model: pin.Model) -> ET.Element:
    """A URDF (its root element) of the table robot with ``model``'s joint placements.

    Links ``base``, ``link_1`` .. ``link_n`` and the tool, massless and without geometry:
    the calibrated chain in a form other tools read.
    """
    spec = robot.spec
    links = link_names(spec)  # type: ignore[arg-type]
    root = ET.Element("robot", name=spec.name)
    for name in [*links, spec.tool_frame]:
        ET.SubElement(root, "link", name=name)
    for i, (name, kind) in enumerate(zip(spec.joints, robot.joint_kinds, strict=True), start=1):
        joint = ET.SubElement(root, "joint", name=name, type=kind)
        _urdf_origin(joint, model.jointPlacements[i].homogeneous)
        ET.SubElement(joint, "parent", link=links[i - 1])
        ET.SubElement(joint, "child", link=links[i])
        ET.SubElement(joint, "axis", xyz="0 0 1")
        lo, hi = model.lowerPositionLimit[i - 1], model.upperPositionLimit[i - 1]
        ET.SubElement(
            joint, "limit", lower=repr(float(lo)), upper=repr(float(hi)), effort="0", velocity="0"
        )
    fixed = ET.SubElement(root, "joint", name=f"{spec.tool_frame}_fixed_joint", type="fixed")
    _urdf_origin(fixed, model.frames[robot.tool_frame_id].placement.homogeneous)
    ET.SubElement(fixed, "parent", link=links[-1])
    ET.SubElement(fixed, "child", link=spec.tool_frame)
    return root


def _urdf_origin(element: ET.Element, placement: np.ndarray) -> None:
    rpy = pin.rpy.matrixToRpy(placement[:3, :3])
    ET.SubElement(
        element,
        "origin",
        xyz=" ".join(repr(float(v)) for v in placement[:3, 3]),
        rpy=" ".join(repr(float(v)) for v in rpy),
    )


def model_source(robot: Any) -> Path:
    """The file a robot's model is read from: its URDF, or a table robot's description."""
    return robot.spec.source if isinstance(robot, TableRobot) else robot.spec.urdf_path
