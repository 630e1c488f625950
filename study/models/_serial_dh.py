"""The paper's D-H-offset model on any serial arm, on its derived modified D-H table.

Four offsets per joint, Δα_{i-1}, Δa_{i-1}, Δθ_i, Δd_i (rad, m; the order of
:func:`study.kinematics.parameter_names` for n joints), added to the table
:func:`study.kinematics.dh_from_chain` derives from the URDF's joint axes; the measured
point (3, with ``tool_point="unknown"``) in the tool frame and the measurement frame (6,
with ``measurement_frame="unknown"``) as in :class:`SerialParameterization`. The measured
point is

    base_in_measurement · E_frame · dh0_in_base · Π_i MDH_i(offsets, q_i) · tool_in_last · p

written once with :func:`study.kinematics.chain` on NumPy arrays and CasADi symbols; its
Pinocchio model (export, compensation) realises the same chain through the robot's
aligned frames (:func:`study.kinematics.aligned_links_from_dh`).

Example:
    >>> from study import load_robot
    >>> model = SerialDHParameterization(load_robot("z1"), "known", "unknown")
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
    translation,
)

from ._parameterization import ERROR_AXES, kabsch
from ._protocol import AtPoses
from ._serial_batch import casadi_at
from ._serial_model import SerialParameterization


class SerialDHParameterization(SerialParameterization):
    """D-H offsets of a serial arm's derived table, marker and frame: P(q, x).

    Implements :class:`study.models.KinematicModel`; ``kind`` is ``"dh"``.

    Args:
        robot: a :class:`study.kinematics.SerialRobot`.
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
        super().__init__(robot, measurement_frame, tool_point, base_in_measurement)
        self.table = dh_from_chain(robot)
        n_joints = robot.n_joints
        names, is_angle = parameter_names(n_joints), list(parameter_is_angle(n_joints))
        if tool_point == "unknown":
            names += ["tool_x_m", "tool_y_m", "tool_z_m"]
            is_angle += [False] * 3
        if measurement_frame == "unknown":
            names += [f"frame_{axis}" for axis in ERROR_AXES]
            is_angle += [axis.endswith("_rad") for axis in ERROR_AXES]
        self.names = tuple(names)
        self.is_angle = np.array(is_angle)
        self.units = tuple("rad" if angle else "m" for angle in is_angle)
        self.n = len(names)

    def pose_entries(self, x: Any, q: Any, cq: Any, sq: Any, math: Math) -> list[list[Any]]:
        """The measured pose (3 x 4 nested list) for parameters x and joint values q.

        ``cq`` and ``sq`` (the joint trigonometry) are not used: each link takes the
        cosine of θ_i + Δθ_i + q_i itself.
        """
        links: list[list[Any]] = []
        if self.measurement_frame == "unknown":
            links.append([error_transform([x[self.n - 6 + i] for i in range(6)], math)])
        links.append([constant(self.table.dh0_in_base)])
        links += dh_links(self.table, x, q, math)
        end = [constant(self.table.tool_in_last)]
        if self.tool_point == "unknown":
            k = 4 * self.robot.n_joints
            end.append(translation(x[k], x[k + 1], x[k + 2]))
        return chain(links, math, constant(self.base_in_measurement)[:3], end)

    def at(self, q: np.ndarray) -> AtPoses:
        """The model at fixed poses q (N, n_joints): its CasADi graph, mapped once."""
        return casadi_at(self, q)

    def links(self, x: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """The n aligned links (4, 4) for these offsets, and the measured point's frame (4, 4)."""
        x = np.asarray(x, float)
        k = 4 * self.robot.n_joints
        tool = self.table.tool_in_last.copy()
        if self.tool_point == "unknown":
            tool = tool @ MATRIX.matrix(translation(*x[k : k + 3]))
        return aligned_links_from_dh(self.table, x[:k], tool)

    def map_sigma(self) -> None:
        """None: the D-H model has no prior."""
        return None


def build_serial_dh_model(
    robot: Any,
    measurements: Any,
    measurement_frame: str = "unknown",
    tool_point: str = "unknown",
) -> SerialDHParameterization:
    """The serial D-H model for these measurements; an unknown frame starts from Kabsch."""
    start = None
    if measurement_frame == "unknown":
        start = kabsch(robot.tool_position(measurements.q), measurements.positions_m)
    return SerialDHParameterization(robot, measurement_frame, tool_point, start)
