"""Feasible configurations of a serial arm from its URDF: joint limits, and self-collision.

A configuration q (n,) of a :class:`~study.kinematics.SerialRobot` is feasible when

(a) it is within the sampling limits (the robot description's, inside the URDF's);
(b) where the URDF has an SRDF (``../srdf/<name>.srdf`` or beside it, as example-robot-
    data ships for the z1), no two links collide: Pinocchio with coal on the URDF's
    collision meshes, placed by the reduced model (the locked joints held where the
    robot description locks them), every pair except those the SRDF disables.

Without an SRDF (example-robot-data's ``tiago_no_hand`` has none) the disabled pairs are
made as MoveIt's setup assistant makes them: the links of one joint or of adjacent joints
(they touch by construction) and the pairs in contact at the neutral configuration (the
URDF's resting pose: a column that the torso lift slides in). A robot built from its
D-H table (:class:`~study.kinematics.TableRobot`) has no collision model: only the joint
limits are tested, and the description says so. On the TIAGo that leaves
172 of 246 pairs, and about 9 % of uniform draws in the joint limits put the hand into
the torso or the base; :attr:`SerialFeasibility.description` says which rule was used. The 6R checks of
:class:`~study.kinematics.FeasibilityChecker` that assume a UR's geometry (the mounting
plane with the shoulder housing exempt, a tracker's line of sight) are not made.

Example:
    >>> import numpy as np
    >>> from study.kinematics import load_robot
    >>> checker = SerialFeasibility(load_robot("z1"))
    >>> checker.self_collision
    True
    >>> checker.feasible(np.array([[0.0, 1.5, -1.0, 0.0, 0.0, 0.0], [0.0] * 6])).tolist()
    [True, False]
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from study.errors import ConfigError

from ._collision import collision_pairs
from ._dhtable import TableRobot
from ._feasible import FeasibilityChecker

#: What the reports say where a robot has no collision model.
NO_COLLISION_MODEL = "self-collision not checked: the robot has no collision model"


class SerialFeasibility:
    """Tells which configurations q (N, n) a serial arm can take (see the module docstring).

    Offers what :func:`~study.kinematics.sample_feasible` needs of a checker:
    ``lower_rad``, ``upper_rad`` (n,) and ``feasible(q)``.

    Args:
        robot: a :class:`~study.kinematics.SerialRobot`.
    """

    def __init__(self, robot):
        self.robot = robot
        model = robot.model
        self.lower_rad = np.maximum(robot.lower_rad, model.lowerPositionLimit)
        self.upper_rad = np.minimum(robot.upper_rad, model.upperPositionLimit)
        self.data = model.createData()
        self.srdf = None
        self.geometry: pin.GeometryModel | None = None
        if isinstance(robot, TableRobot):  # built from a D-H table: no meshes to collide
            return
        geom, self.srdf = collision_pairs(robot)
        self.geometry, self.geometry_data = geom, geom.createData()

    @property
    def self_collision(self) -> bool:
        """Whether self-collision is tested (not on a robot without a collision model).

        From the SRDF or generated pairs; a :class:`~study.kinematics.TableRobot` has none.
        """
        return self.geometry is not None

    @property
    def description(self) -> str:
        """The tests made, in words (for ``plan.json`` and messages)."""
        if self.geometry is None:
            return f"joint limits; {NO_COLLISION_MODEL}"
        if self.srdf is not None:
            return f"joint limits; self-collision (coal, pairs of {self.srdf.name} disabled)"
        return (
            f"joint limits; self-collision (coal; {self.robot.spec.urdf_path.name} has no SRDF: "
            "the pairs of adjacent links and those in contact at the neutral configuration "
            "disabled, as MoveIt's setup assistant does)"
        )

    def feasible(self, q: np.ndarray) -> np.ndarray:
        """Shape (N,) bool: which configurations q (N, n) pass every test."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if q.ndim != 2 or q.shape[1] != self.robot.n_joints:
            raise ConfigError(
                f"configurations: expected shape (N, {self.robot.n_joints}), found {q.shape}"
            )
        ok = np.all((q >= self.lower_rad) & (q <= self.upper_rad), axis=1)
        if self.geometry is None:
            return ok
        model, data = self.robot.model, self.data
        for k in np.flatnonzero(ok):
            pin.forwardKinematics(model, data, q[k])
            pin.updateGeometryPlacements(model, data, self.geometry, self.geometry_data)
            ok[k] = not pin.computeCollisions(self.geometry, self.geometry_data, True)
        return ok


def feasibility_checker(robot, tracker_m=None):
    """The feasibility tests of a robot: a 6R D-H arm's or a serial arm's.

    :class:`FeasibilityChecker` for a :class:`~study.kinematics.Robot`,
    :class:`SerialFeasibility` for a serial arm from its URDF.

    Args:
        robot: a :class:`~study.kinematics.Robot` or :class:`~study.kinematics.SerialRobot`.
        tracker_m: (3,) a tracker's position in the base frame, m (a 6R arm only).

    Raises:
        ConfigError: a tracker for a serial arm (its line of sight is tested on 6R arms only).
    """
    if not getattr(robot, "is_serial", False):
        return FeasibilityChecker(robot, tracker_m=tracker_m)
    if tracker_m is not None:
        raise ConfigError(
            f"tracker: the line-of-sight tests are made on 6R arms only, not on the serial "
            f"arm {robot.name!r}"
        )
    return SerialFeasibility(robot)
