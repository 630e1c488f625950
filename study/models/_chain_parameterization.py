"""The members of the model family on any chain: joint-placement errors, or derived D-H offsets.

:class:`ChainParameterization`: a 6-D error (3 translations, 3 small rotations) on every
joint placement, in the joint's aligned frame (z along its axis) between the nominal
placement and the joint's motion, as FIGAROH's ``full_params`` applies it. With the
marker and the frame of :class:`~study.models.BaseParameterization`, the measured point
is

    base_in_measurement · E_frame · Π_i (link_i · E_i · motion_z(q_i)) · tool · p

written once with :func:`study.kinematics.chain` on NumPy arrays and CasADi symbols, and
batched over the rows in NumPy (:func:`~study.models._chain_batch.chain_at`). Three
models are subsets of it (:func:`~study.models.serial_model`):

``registration``: the frame and the marker alone (the arm at nominal);
``offsets``: plus each joint's offset along its own axis (rz for a revolute joint, dz
for a prismatic one);
``complete``: every joint error; with ``map_scale`` a Gaussian prior (MAP) holds the
joint errors near zero: σ = ``map_scale`` × (1 mm, 1 mrad).

:class:`ChainDHParameterization`: the paper's four D-H offsets per joint, Δα_{i-1},
Δa_{i-1}, Δθ_i, Δd_i (rad, m; the order of :func:`study.kinematics.parameter_names` for
n joints), added to the table :func:`study.kinematics.dh_from_chain` derives from the
URDF's joint axes:

    base_in_measurement · E_frame · dh0_in_base · Π_i MDH_i(offsets, q_i) · tool_in_last · p

its Pinocchio model (export, compensation) realises the same chain through the robot's
aligned frames (:func:`study.kinematics.aligned_links_from_dh`).

Example:
    >>> from study import load_robot
    >>> model = ChainParameterization(load_robot("tiago"), "unknown", "unknown")
    >>> model.n, model.names[0], model.names[-1]
    (57, 'torso_lift_joint_dx_m', 'frame_rz_rad')
    >>> model = ChainDHParameterization(load_robot("z1"), "known", "unknown")
    >>> model.n, model.names[0], model.names[-1]
    (27, 'd_alpha_rad[0]', 'tool_z_m')
"""

from __future__ import annotations

from typing import Any

import numpy as np

from study.kinematics import (
    MATRIX,
    Math,
    aligned_links_from_dh,
    chain,
    constant,
    dh_from_chain,
    dh_links,
    error_transform,
    parameter_is_angle,
    parameter_names,
    rot_z,
    translation,
)

from ._chain_batch import chain_at
from ._parameterization import ERROR_AXES, BaseParameterization, start_frame
from ._protocol import AtPoses

#: The error along a joint's own axis: its offset (the encoder's zero), under a flat prior.
AXIS_OFFSET = {"revolute": "rz_rad", "prismatic": "dz_m"}
#: The D-H offset along a joint's own axis: Δθ (revolute) or Δd (prismatic).
_DH_AXIS_OFFSET = {"revolute": "d_theta_rad", "prismatic": "d_d_m"}
#: The prior σ of a joint error at ``map_scale`` = 1: 1 mm and 1 mrad.
MAP_UNIT = (1e-3, 1e-3)


class ChainParameterization(BaseParameterization):
    """Joint-placement errors, marker and frame of any chain: P(q, x).

    Implements :class:`study.models.KinematicModel` and :class:`study.models.WithPrior`.
    ``kind`` is ``"serial"``.

    Args:
        robot: a :class:`study.kinematics.Robot`.
        measurement_frame: ``"known"`` or ``"unknown"`` (6 frame parameters).
        tool_point: ``"known"`` or ``"unknown"`` (3 marker parameters).
        base_in_measurement: (4, 4) the base frame in the device's frame at x = 0.
        map_scale: None (no prior), or the scale of the Gaussian prior on joint errors.
    """

    kind = "serial"

    def __init__(
        self,
        robot: Any,
        measurement_frame: str = "known",
        tool_point: str = "known",
        base_in_measurement: np.ndarray | None = None,
        map_scale: float | None = None,
    ):
        self.map_scale = map_scale
        super().__init__(
            robot, measurement_frame, tool_point, base_in_measurement, robot.tool_in_flange
        )

    def arm_parameters(self) -> tuple[list[str], list[bool]]:
        """A 6-D error per joint placement, ``JOINT_dx_m`` … ``JOINT_rz_rad``."""
        names = [f"{joint}_{axis}" for joint in self.robot.joint_names for axis in ERROR_AXES]
        return names, [name.endswith("_rad") for name in names]

    def axis_offsets(self) -> list[str]:
        """Each joint's error along its own axis: rz (revolute) or dz (prismatic)."""
        robot = self.robot
        return [
            f"{j}_{AXIS_OFFSET[k]}"
            for j, k in zip(robot.joint_names, robot.joint_kinds, strict=True)
        ]

    def pose_entries(self, x: Any, q: Any, cq: Any, sq: Any, math: Math) -> list[list[Any]]:
        """The measured pose (3 x 4 nested list) for parameters x and joint values q."""
        links: list[list[Any]] = [self.frame_factors(x, math)]
        for j, (link, kind) in enumerate(
            zip(self.robot.nominal_links, self.robot.joint_kinds, strict=True)
        ):
            motion = rot_z(cq[j], sq[j]) if kind == "revolute" else translation(0.0, 0.0, q[j])
            error = error_transform([x[6 * j + i] for i in range(6)], math)
            links.append([constant(link), error, motion])
        end = [constant(self.tool_in_flange), *self.marker_factors(x)]
        return chain(links, math, self.start(), end)

    def at(self, q: np.ndarray) -> AtPoses:
        """The model at fixed poses q (N, n_joints): NumPy over the rows (:func:`chain_at`)."""
        return chain_at(self, q)

    def map_sigma(self) -> np.ndarray | None:
        """Shape (n,): the MAP prior σ (inf: flat, for the marker, frame and axis offsets), or None."""
        if self.map_scale is None:
            return None
        sigma = np.where(self.is_angle, MAP_UNIT[1], MAP_UNIT[0]) * self.map_scale
        flat = set(self.registration()) | set(self.axis_offsets())
        return np.where([name in flat for name in self.names], np.inf, sigma)

    def links(self, x: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """The n links (4, 4) with their errors, and the measured point's frame (4, 4)."""
        x = np.asarray(x, float)
        links = [
            link @ error_transform(x[6 * j : 6 * j + 6], MATRIX)
            for j, link in enumerate(self.robot.nominal_links)
        ]
        return links, self.marker_frame(x, self.tool_in_flange.copy())

    def describe(self) -> dict[str, Any]:
        """What the model is, as ``parameters.json`` stores it (with ``map_scale`` if any)."""
        out = super().describe()
        if self.map_scale is not None:
            out["map_scale"] = self.map_scale
        return out


class ChainDHParameterization(BaseParameterization):
    """D-H offsets of a chain's derived table, marker and frame: P(q, x).

    Implements :class:`study.models.KinematicModel` and :class:`study.models.WithPrior`
    (no prior); ``kind`` is ``"dh"``.

    Args:
        robot: a :class:`study.kinematics.Robot`.
        measurement_frame: ``"known"`` or ``"unknown"`` (6 frame parameters).
        tool_point: ``"known"`` or ``"unknown"`` (3 marker parameters).
        base_in_measurement: (4, 4) the base frame in the device's frame at x = 0.

    Raises:
        RobotError: the chain has no D-H form (:func:`study.kinematics.dh_from_chain`).
    """

    kind = "dh"

    def __init__(
        self,
        robot: Any,
        measurement_frame: str = "known",
        tool_point: str = "known",
        base_in_measurement: np.ndarray | None = None,
    ):
        self.table = dh_from_chain(robot)
        super().__init__(
            robot, measurement_frame, tool_point, base_in_measurement, robot.tool_in_flange
        )

    def arm_parameters(self) -> tuple[list[str], list[bool]]:
        """The four D-H offsets per joint, in the order of ``parameter_names(n)``."""
        n_joints = self.robot.n_joints
        return parameter_names(n_joints), [bool(a) for a in parameter_is_angle(n_joints)]

    def axis_offsets(self) -> list[str]:
        """Each joint's offset along its own axis: Δθ (revolute) or Δd (prismatic)."""
        return [f"{_DH_AXIS_OFFSET[k]}[{j}]" for j, k in enumerate(self.robot.joint_kinds)]

    def pose_entries(self, x: Any, q: Any, cq: Any, sq: Any, math: Math) -> list[list[Any]]:
        """The measured pose (3 x 4 nested list) for parameters x and joint values q.

        ``cq`` and ``sq`` (the joint trigonometry) are not used: each link takes the
        cosine of θ_i + Δθ_i + q_i itself.
        """
        links: list[list[Any]] = [self.frame_factors(x, math)]
        links.append([constant(self.table.dh0_in_base)])
        links += dh_links(self.table, x, q, math)
        end = [constant(self.table.tool_in_last), *self.marker_factors(x)]
        return chain(links, math, self.start(), end)

    def links(self, x: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """The n aligned links (4, 4) for these offsets, and the measured point's frame (4, 4)."""
        x = np.asarray(x, float)
        tool = self.marker_frame(x, self.table.tool_in_last.copy())
        return aligned_links_from_dh(self.table, x[: 4 * self.robot.n_joints], tool)

    def map_sigma(self) -> None:
        """None: the D-H model has no prior."""
        return None


#: The former names of the chain members.
SerialParameterization = ChainParameterization
SerialDHParameterization = ChainDHParameterization


def build_serial_model(
    robot: Any,
    measurements: Any,
    measurement_frame: str = "unknown",
    tool_point: str = "unknown",
    map_scale: float | None = None,
) -> ChainParameterization:
    """The full chain model for these measurements; an unknown frame starts from Kabsch."""
    start = start_frame(robot, measurements, measurement_frame)
    return ChainParameterization(robot, measurement_frame, tool_point, start, map_scale)


def build_serial_dh_model(
    robot: Any,
    measurements: Any,
    measurement_frame: str = "unknown",
    tool_point: str = "unknown",
) -> ChainDHParameterization:
    """The chain's D-H model for these measurements; an unknown frame starts from Kabsch."""
    start = start_frame(robot, measurements, measurement_frame)
    return ChainDHParameterization(robot, measurement_frame, tool_point, start)
