"""A calibrated model as a UR ``calibration.yaml`` (the ``ur_description`` kinematics format).

``ur_description`` (and UR's ``ur_calibration`` tool, which reads a controller's factory
calibration) describe a UR arm by the origin of each of its six joints, in the frame of
the previous one: ``x, y, z`` (m) and ``roll, pitch, yaw`` (rad), followed by a fixed
``wrist_3 → flange → tool0``. :func:`study.cell.ur_yaml_chain` and
:func:`study.cell.chain_in_dh_frames` read such a file into the robot's D-H frames;
:func:`ur_calibration_yaml` is their inverse: it writes the six links of a calibrated
parameterization back as joint origins, with a ``hash: calib_<digits>`` derived from the
values. The nominal kinematics that fix the joint frames are ``ur_description``'s defaults
(:data:`UR10E_DEFAULT_KINEMATICS`, :data:`study.cell.UR5_DEFAULT_KINEMATICS`); for another
robot they are derived from its D-H table the same way (joint frame = D-H frame).

What a joint origin cannot hold is written beside ``kinematics`` as two extra sections,
which ``ur_description`` ignores (it reads ``kinematics`` only):

``tcp_in_tool0``: the calibrated tool frame (the measured point, or the complete model's
    tool error) in the calibrated ``tool0``: what to enter as the TCP on the pendant;
``base_in_measurement``: the robot's base in the measuring device's frame, when it was
    identified.

Example:
    >>> from study import load_robot
    >>> from study.models import Parameterization
    >>> robot = load_robot("ur5")
    >>> model = Parameterization(robot, "complete")
    >>> text = ur_calibration_yaml(robot, model, np.zeros(model.n))
    >>> print(text.splitlines()[3:6])
    ['kinematics:', '  shoulder:', '    x: 0.0']
    >>> kinematics = read_ur_calibration(robot, text).kinematics
    >>> kinematics["forearm"]["x"], kinematics["wrist_3"]["yaw"] == np.pi
    (-0.425, True)
"""

from __future__ import annotations

import hashlib
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from study.errors import ConfigError
from study.kinematics import (
    N_JOINTS,
    UR5_DEFAULT_KINEMATICS,
    UR_JOINTS,
    chain_in_dh_frames,
    ur_default_kinematics,
    ur_yaml_chain,
)
from study.kinematics._ur import _read_yaml
from study.models import KinematicModel

AXES = ("x", "y", "z", "roll", "pitch", "yaw")
#: Values closer to zero than this are written as 0.0 (m or rad): no -0.0, no 1e-17 noise.
ZERO_SNAP = 1e-15
HASH_DIGITS_MODULUS = 2**64

# ur_description's default UR10e kinematics, from UR's published standard D-H (d1 = 0.1807,
# a2 = -0.6127, a3 = -0.57155, d4 = 0.17415, d5 = 0.11985, d6 = 0.11655 m), as the UR5's.
UR10E_DEFAULT_KINEMATICS = ur_default_kinematics(
    0.1807, -0.6127, -0.57155, 0.17415, 0.11985, 0.11655
)
# ur_description's default UR10 (CB) kinematics, from its standard D-H (d1 = 0.1273,
# a2 = -0.612, a3 = -0.5723, d4 = 0.163941, d5 = 0.1157, d6 = 0.0922 m).
UR10_DEFAULT_KINEMATICS = ur_default_kinematics(0.1273, -0.612, -0.5723, 0.163941, 0.1157, 0.0922)
DEFAULT_KINEMATICS = {
    "shoulder": (0, 0, 0.1807, 0, 0, 0),
    "upper_arm": (0, 0, 0, np.pi / 2, 0, 0),
    "forearm": (-0.6127, 0, 0, 0, 0, 0),
    "wrist_1": (-0.57155, 0, 0.17415, 0, 0, 0),
    "wrist_2": (0, -0.11985, 0, np.pi / 2, 0, 0),
    "wrist_3": (0, 0.11655, 0, np.pi / 2, np.pi, np.pi),
}
# ur_description's default UR10 (CB) kinematics, from its standard D-H (d1 = 0.1273,
# a2 = -0.612, a3 = -0.5723, d4 = 0.163941, d5 = 0.1157, d6 = 0.0922 m), written the same way.
UR10_DEFAULT_KINEMATICS = {
    "shoulder": (0, 0, 0.1273, 0, 0, 0),
    "upper_arm": (0, 0, 0, np.pi / 2, 0, 0),
    "forearm": (-0.612, 0, 0, 0, 0, 0),
    "wrist_1": (-0.5723, 0, 0.163941, 0, 0, 0),
    "wrist_2": (0, -0.1157, 0, np.pi / 2, 0, 0),
    "wrist_3": (0, 0.0922, 0, np.pi / 2, np.pi, np.pi),
}
DEFAULT_KINEMATICS = {
    "ur5": UR5_DEFAULT_KINEMATICS,
    "ur10": UR10_DEFAULT_KINEMATICS,
    "ur10e": UR10E_DEFAULT_KINEMATICS,
}


def _wrap(angle: float, reference: float) -> float:
    """``angle`` shifted by a multiple of 2π to lie nearest ``reference``."""
    return angle + 2 * math.pi * round((reference - angle) / (2 * math.pi))


def rpy_near(rotation: np.ndarray, reference=(0.0, 0.0, 0.0)) -> tuple[float, float, float]:
    """Roll, pitch, yaw of a rotation (R = Rz(yaw) Ry(pitch) Rx(roll)), on the branch nearest ``reference``.

    Every rotation has two RPY triples (and 2π shifts of each angle); UR's files write
    the one nearest the nominal, e.g. ``wrist_3: roll π/2, pitch π, yaw π`` for Rx(-π/2).
    """
    roll, pitch, yaw = (float(v) for v in pin.rpy.matrixToRpy(np.asarray(rotation, float)))
    best = None
    for branch in ((roll, pitch, yaw), (roll + math.pi, math.pi - pitch, yaw + math.pi)):
        shifted = tuple(_wrap(a, r) for a, r in zip(branch, reference, strict=True))
        gap = sum((a - r) ** 2 for a, r in zip(shifted, reference, strict=True))
        if best is None or gap < best[0] - 1e-12:
            best = (gap, shifted)
    return best[1]


def _pose(entry) -> np.ndarray:
    values = [entry[k] for k in AXES] if isinstance(entry, dict) else list(entry)
    out = np.eye(4)
    out[:3, :3] = pin.rpy.rpyToMatrix(*(float(v) for v in values[3:]))
    out[:3, 3] = values[:3]
    return out


def _entry(pose: np.ndarray, reference=None) -> dict:
    reference = (
        (0.0, 0.0, 0.0) if reference is None else tuple(float(v) for v in list(reference)[3:])
    )
    values = [float(v) for v in pose[:3, 3]] + list(rpy_near(pose[:3, :3], reference))
    return {axis: (0.0 if abs(v) < ZERO_SNAP else v) for axis, v in zip(AXES, values, strict=True)}


def default_kinematics(robot) -> dict:
    """The nominal ``ur_description`` kinematics of the robot: joint name -> (x, y, z, roll, pitch, yaw).

    The UR5 and UR10e use the published defaults; any other robot gets its D-H links at
    q = 0 (joint frame = D-H frame), which is how those defaults are made.
    """
    if robot.name in DEFAULT_KINEMATICS:
        return DEFAULT_KINEMATICS[robot.name]
    return {
        name: tuple(_entry(link).values())
        for name, link in zip(UR_JOINTS, robot.link_transforms(), strict=True)
    }


def _joint_to_dh(robot, nominal) -> list[np.ndarray]:
    """M_i: the nominal joint frame i in D-H frame i (constant on link i), as chain_in_dh_frames uses."""
    dh_frames, pose = [], np.eye(4)
    for link in robot.link_transforms():
        pose = pose @ link
        dh_frames.append(pose)
    return [
        np.linalg.inv(dh) @ joint for dh, joint in zip(dh_frames, nominal.frames(), strict=True)
    ]


def _format(value: float) -> str:
    """A float YAML 1.1 readers (PyYAML, xacro) take as a float: always a '.' before an exponent."""
    text = repr(float(value))
    if "e" in text and "." not in text.split("e")[0]:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}.0e{exponent}"
    return text


def _block(name: str, entry: dict, indent: str) -> list[str]:
    return [f"{indent}{name}:"] + [f"{indent}  {axis}: {_format(entry[axis])}" for axis in AXES]


def calibration_hash(kinematics: dict) -> str:
    """``calib_<digits>``: a 64-bit number from the SHA-256 of the formatted joint values."""
    text = "\n".join(
        f"{name} " + " ".join(_format(kinematics[name][a]) for a in AXES) for name in UR_JOINTS
    )
    digest = (
        int.from_bytes(hashlib.sha256(text.encode("ascii")).digest()[:8], "big")
        % HASH_DIGITS_MODULUS
    )
    return f"calib_{digest}"


def kinematics_from_links(
    robot, links: list[np.ndarray], tool: np.ndarray
) -> tuple[dict, np.ndarray]:
    """Joint origins of a chain in the robot's D-H frames (as :meth:`study.robot.Robot.model_with_links` takes it).

    Args:
        robot: the :class:`study.kinematics.Robot` whose D-H frames the links are in.
        links: six (4, 4) link transforms, D-H frame i-1 to D-H frame i at q = 0.
        tool: (4, 4) the tool frame in D-H frame 6.

    Returns:
        ``kinematics`` (joint name -> dict of x, y, z, roll, pitch, yaw, each on the RPY
        branch nearest the nominal) and ``tcp_in_tool0`` (4, 4): the tool in the ``tool0``
        these joint origins give.
    """
    nominal_values = default_kinematics(robot)
    nominal = ur_yaml_chain(nominal_values)
    joint_to_dh = _joint_to_dh(robot, nominal)
    kinematics, previous = {}, np.eye(4)
    for i, name in enumerate(UR_JOINTS):
        joint_link = np.linalg.inv(previous) @ links[i] @ joint_to_dh[i]
        kinematics[name] = _entry(joint_link, nominal_values[name])
        previous = joint_to_dh[i]
    tool0_in_dh6 = joint_to_dh[N_JOINTS - 1] @ nominal.tool
    return kinematics, np.linalg.inv(tool0_in_dh6) @ tool


def ur_kinematics(robot, parameterization, x: np.ndarray) -> tuple[dict, np.ndarray]:
    """The joint origins of a calibrated model and the TCP left over (see :func:`kinematics_from_links`)."""
    links, tool = parameterization.links(np.asarray(x, float))
    return kinematics_from_links(robot, links, tool)


def calibration_yaml_text(
    robot, kinematics: dict, tcp_in_tool0: np.ndarray, base_in_measurement: np.ndarray | None = None
) -> str:
    """The ``calibration.yaml`` text of joint origins, a TCP and (optionally) a measurement frame."""
    lines = [
        f"# Kinematic calibration of {robot.name}, written by study.urexport: ur_description format",
        "# (joint origins: x, y, z in m, roll, pitch, yaw in rad; tool0 fixed to wrist_3 as in ur_description).",
        "# tcp_in_tool0 and base_in_measurement are extra sections, not read by ur_description.",
        "kinematics:",
    ]
    for name in UR_JOINTS:
        lines += _block(name, kinematics[name], "  ")
    lines.append(f"  hash: {calibration_hash(kinematics)}")
    lines += _block("tcp_in_tool0", _entry(tcp_in_tool0), "")
    if base_in_measurement is not None:
        lines += _block("base_in_measurement", _entry(base_in_measurement), "")
    return "\n".join(lines) + "\n"


def ur_calibration_yaml(robot, parameterization: KinematicModel, x: np.ndarray) -> str:
    """A UR ``calibration.yaml`` of a calibrated model (see the module docstring).

    Args:
        robot: the :class:`study.robot.Robot` (the UR5, the UR10e, or another 6R arm).
        parameterization: the fitted model (a :class:`study.models.KinematicModel`: a
            :class:`study.models.Parameterization`, a
            :class:`study.models.SubsetParameterization`, ...).
        x: its parameters, shape (n,).

    Returns:
        The YAML text: ``kinematics`` (six joints and ``hash``), ``tcp_in_tool0`` and, if the
        measurement frame was identified, ``base_in_measurement``.
    """
    kinematics, tcp = ur_kinematics(robot, parameterization, x)
    base = None
    if parameterization.measurement_frame == "unknown":
        base = parameterization.measurement_frame_pose(x)
    return calibration_yaml_text(robot, kinematics, tcp, base)


@dataclass(frozen=True)
class URCalibration:
    """A ``calibration.yaml`` read back.

    Attributes:
        model: a Pinocchio model of the robot with these joint origins; its tool frame is
            ``tool0 · tcp_in_tool0``.
        kinematics: joint name -> dict of x, y, z, roll, pitch, yaw (and ``hash``).
        tcp_in_tool0: (4, 4), identity when the file has no such section.
        base_in_measurement: (4, 4) or None.
    """

    model: pin.Model
    kinematics: dict
    tcp_in_tool0: np.ndarray
    base_in_measurement: np.ndarray | None


def read_ur_calibration(robot, text: str) -> URCalibration:
    """Read a ``calibration.yaml`` (this module's, or a ``ur_calibration`` one) for ``robot``."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "calibration.yaml"
        path.write_text(text, encoding="utf-8")
        data = _read_yaml(path)
    kinematics = data.get("kinematics")
    if not isinstance(kinematics, dict):
        raise ConfigError("calibration.yaml: expected a 'kinematics' section")
    for name in UR_JOINTS:
        entry = kinematics.get(name)
        if not isinstance(entry, dict) or any(not isinstance(entry.get(a), float) for a in AXES):
            raise ConfigError(
                f"calibration.yaml: kinematics.{name}: expected numbers {', '.join(AXES)}"
            )
    links, tool = chain_in_dh_frames(
        robot, ur_yaml_chain(kinematics), ur_yaml_chain(default_kinematics(robot))
    )
    tcp = _pose(data["tcp_in_tool0"]) if isinstance(data.get("tcp_in_tool0"), dict) else np.eye(4)
    base = (
        _pose(data["base_in_measurement"])
        if isinstance(data.get("base_in_measurement"), dict)
        else None
    )
    return URCalibration(robot.model_with_links(links, tool @ tcp), kinematics, tcp, base)


def read_ur_calibration_yaml(robot, text: str) -> pin.Model:
    """A Pinocchio model of ``robot`` from a ``calibration.yaml`` text (tool frame: tool0 · TCP)."""
    return read_ur_calibration(robot, text).model
