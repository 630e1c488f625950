"""The types the calibration functions share: what makes a candidate model.

A :data:`ModelFactory` builds a :class:`study.models.KinematicModel` for a
:class:`study.kinematics.Robot` from the rows it will be fitted on (an unknown
measurement frame's Kabsch start, the joints those rows load).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, TypeAlias

from study.kinematics import Robot
from study.models import KinematicModel

if TYPE_CHECKING:
    from study.measurements import Measurements

#: ``factory(robot, measurements) -> model``: one candidate of ``--model auto``.
ModelFactory: TypeAlias = Callable[[Robot, "Measurements"], KinematicModel]
#: Candidate names and their factories (``auto``'s candidates).
Factories: TypeAlias = dict[str, ModelFactory]
