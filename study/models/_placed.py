"""The Pinocchio model and the measurement frame, derived from a model's link placements.

:class:`Parameterization` (the 6R D-H arms) and :class:`SerialParameterization` (any serial
arm) both give ``links(x)`` and end their parameter vector with the frame's 6-D error when
the measurement frame is unknown; :class:`Placed` turns those into a Pinocchio model and
the frame's pose, once for both.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from study.kinematics import MATRIX, error_transform


class Placed:
    """``pinocchio_model`` and ``measurement_frame_pose`` from ``links`` and the frame error.

    A subclass provides ``robot`` (with ``model_with_links``), ``links(x)``, ``n``,
    ``measurement_frame`` and ``base_in_measurement``.
    """

    robot: Any
    n: int
    measurement_frame: str
    base_in_measurement: np.ndarray

    def links(self, x: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """The link transforms and the tool transform for x (each (4, 4))."""
        raise NotImplementedError

    def pinocchio_model(self, x: np.ndarray) -> pin.Model:
        """A Pinocchio model of the robot with parameters x (its tool frame = the measured point)."""
        links, tool = self.links(x)
        return self.robot.model_with_links(links, tool)

    def measurement_frame_pose(self, x: np.ndarray) -> np.ndarray:
        """(4, 4): the robot's base frame in the measuring device's frame, for x."""
        if self.measurement_frame == "known":
            return self.base_in_measurement.copy()
        return self.base_in_measurement @ error_transform(x[self.n - 6 :], MATRIX)
