"""UR kinematics files as joint chains: ``ur_description`` YAML and standard D-H deltas."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from study.errors import ConfigError

from ._chain import chain_frames
from ._dh import N_JOINTS
from ._transforms import MATRIX, rot_x, rot_z

if TYPE_CHECKING:
    from ._robot import Robot


def ur_default_kinematics(
    d1: float, a2: float, a3: float, d4: float, d5: float, d6: float
) -> dict[str, tuple[float, ...]]:
    """ur_description's default kinematics (x, y, z, roll, pitch, yaw per joint), m and rad.

    Written from UR's published standard D-H lengths, m: joint i's origin is
    Tx(a_{i-1}) Rx(alpha_{i-1}) Tz(d_i), the same for every UR (only the lengths differ).

    Example:
        >>> ur_default_kinematics(0.1, -0.4, -0.3, 0.11, 0.09, 0.08)["wrist_2"][:2]
        (0, -0.09)
    """
    return {
        "shoulder": (0, 0, d1, 0, 0, 0),
        "upper_arm": (0, 0, 0, np.pi / 2, 0, 0),
        "forearm": (a2, 0, 0, 0, 0, 0),
        "wrist_1": (a3, 0, d4, 0, 0, 0),
        "wrist_2": (0, -d5, 0, np.pi / 2, 0, 0),
        "wrist_3": (0, d6, 0, np.pi / 2, np.pi, np.pi),
    }


# ur_description's default UR5 kinematics (x, y, z, roll, pitch, yaw per joint).
UR5_DEFAULT_KINEMATICS = ur_default_kinematics(0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823)
UR_JOINTS = ("shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3")
# UR5 standard D-H (the frame of calibration.conf deltas).
UR5_STANDARD_DH = {
    "a": (0, -0.425, -0.39225, 0, 0, 0),
    "d": (0.089159, 0, 0, 0.10915, 0.09465, 0.0823),
    "alpha": (np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0),
    "theta": (0, 0, 0, 0, 0, 0),
}


def _homogeneous(rotation: np.ndarray, translation: Any) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rotation, translation
    return out


def _rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    return pin.rpy.rpyToMatrix(float(roll), float(pitch), float(yaw))


def _rot(axis: str, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return MATRIX.matrix((rot_x if axis == "x" else rot_z)(c, s))[:3, :3]


@dataclass(frozen=True)
class JointChain:
    """A serial chain in joint frames: J_i = J_{i-1} · links[i] · Rz(q_i); tool = J_6 · tool.

    Each joint frame has its z axis on the joint axis. All (4, 4), m.
    """

    links: tuple[np.ndarray, ...]
    tool: np.ndarray

    def frames(self) -> list[np.ndarray]:
        """Joint frames at q = 0, each (4, 4)."""
        return [
            after[-1] for after in chain_frames([[link] for link in self.links], MATRIX, np.eye(4))
        ]


def ur_yaml_chain(kinematics: dict[str, Any]) -> JointChain:
    """The chain of a ``ur_description`` kinematics dict (joint origin x, y, z, roll, pitch, yaw)."""
    links = []
    for name in UR_JOINTS:
        entry = kinematics[name]
        if isinstance(entry, dict):
            values = [entry[k] for k in ("x", "y", "z", "roll", "pitch", "yaw")]
        else:
            values = list(entry)
        links.append(_homogeneous(_rpy(*values[3:]), values[:3]))
    # flange = wrist_3 · rpy(0, -pi/2, -pi/2); tool0 = flange · rpy(pi/2, 0, pi/2)
    tool = _homogeneous(_rpy(0, -np.pi / 2, -np.pi / 2) @ _rpy(np.pi / 2, 0, np.pi / 2), [0, 0, 0])
    return JointChain(tuple(links), tool)


def standard_dh_chain(
    a: Sequence[float], d: Sequence[float], alpha: Sequence[float], theta: Sequence[float]
) -> JointChain:
    """The chain of a standard D-H table: F_i = F_{i-1} Rz(θ_i + q_i) Tz(d_i) Tx(a_i) Rx(α_i)."""
    after = [
        _homogeneous(np.eye(3), [0, 0, d[i]])
        @ _homogeneous(np.eye(3), [a[i], 0, 0])
        @ _homogeneous(_rot("x", alpha[i]), [0, 0, 0])
        for i in range(N_JOINTS)
    ]
    before = [_homogeneous(_rot("z", theta[i]), [0, 0, 0]) for i in range(N_JOINTS)]
    links = [before[0]] + [after[i - 1] @ before[i] for i in range(1, N_JOINTS)]
    return JointChain(tuple(links), after[-1])


def chain_in_dh_frames(
    robot: Robot, chain: JointChain, nominal: JointChain
) -> tuple[list[np.ndarray], np.ndarray]:
    """Express a chain in the robot's D-H frames, through the nominal version of the same chain.

    The nominal chain fixes the constant transform M_i between D-H frame i and joint frame i
    (both ride on link i with z on axis i). Returns six link transforms and the tool in
    D-H frame 6, as :meth:`study.kinematics.Robot.model_with_links` takes them.
    """
    dh_links = [[link] for link in robot.link_transforms()]
    dh_frames = [after[-1] for after in chain_frames(dh_links, MATRIX, np.eye(4))]
    joint_to_dh = [
        np.linalg.inv(dh) @ joint for dh, joint in zip(dh_frames, nominal.frames(), strict=True)
    ]
    previous = np.eye(4)
    links = []
    for i in range(N_JOINTS):
        links.append(previous @ chain.links[i] @ np.linalg.inv(joint_to_dh[i]))
        previous = joint_to_dh[i]
    return links, joint_to_dh[-1] @ chain.tool


def _read_yaml(path: Path) -> dict:
    """A tiny reader for the two YAML shapes of ``shared/data`` (no YAML dependency, nothing evaluated)."""
    out: dict = {}
    stack: list[tuple[int, dict]] = [(-1, out)]
    for number, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        line = raw.split("#", 1)[0].rstrip()
        if not line.strip():
            continue
        indent = len(line) - len(line.lstrip())
        key, sep, value = line.strip().partition(":")
        if not sep:
            raise ConfigError(
                f"{path}: line {number}: expected 'key: value', found {raw.strip()!r}"
            )
        while stack[-1][0] >= indent:
            stack.pop()
        parent = stack[-1][1]
        value = value.strip()
        if not value:
            parent[key] = {}
            stack.append((indent, parent[key]))
        elif value.startswith("["):
            parent[key] = [float(v) for v in value.strip("[]").split(",")]
        else:
            try:
                parent[key] = float(value)
            except ValueError:
                parent[key] = value
    return out
