"""What a model that wraps another passes through: the robot, its frames, its kind.

:class:`SubsetParameterization`, :class:`WithOrientation` and :class:`CompliantModel`
change what is fitted; the robot, the kind of model and the measurement frame and tool
point stay the wrapped model's. :class:`Wrapper` holds those explicit pass-throughs once
(no ``__getattr__`` forwarding: every member of :class:`KinematicModel` is spelt out).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from study.kinematics import Robot


class Wrapper:
    """The wrapped model ``base``'s robot, kind and frames, passed through.

    Attributes:
        base: the wrapped model (a :class:`study.models.KinematicModel`).
    """

    base: Any

    @property
    def robot(self) -> Robot:
        """The robot modelled."""
        return self.base.robot

    @property
    def kind(self) -> str:
        """``"dh"`` or ``"complete"``."""
        return self.base.kind

    @property
    def measurement_frame(self) -> str:
        """``"known"`` or ``"unknown"``."""
        return self.base.measurement_frame

    @property
    def tool_point(self) -> str:
        """``"known"`` or ``"unknown"``."""
        return self.base.tool_point

    @property
    def base_in_measurement(self) -> np.ndarray:
        """(4, 4): the base frame in the measuring device's frame at x = 0."""
        return self.base.base_in_measurement

    @property
    def tool_in_flange(self) -> np.ndarray:
        """(4, 4): the measured point's frame in D-H frame 6 at x = 0."""
        return self.base.tool_in_flange
