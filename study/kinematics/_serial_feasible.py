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
URDF's resting pose: a column that the torso lift slides in). On the TIAGo that leaves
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

from study.errors import ConfigError, RobotError

from ._feasible import FeasibilityChecker, collision_model, srdf_path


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
        try:
            srdf = srdf_path(robot)
        except RobotError:
            srdf = None
        self.srdf = srdf
        geom = collision_model(robot, srdf) if srdf is not None else generated_pairs(robot)
        self.geometry, self.geometry_data = geom, geom.createData()
        self.data = model.createData()

    @property
    def self_collision(self) -> bool:
        """Whether self-collision is tested (always: from the SRDF, or generated pairs)."""
        return self.geometry is not None

    @property
    def description(self) -> str:
        """The tests made, in words (for ``plan.json`` and messages)."""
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


def generated_pairs(robot) -> pin.GeometryModel:
    """The collision model of a URDF without an SRDF: adjacent and resting contacts disabled.

    Every pair of collision objects, but those on one joint or on a joint and its parent,
    and those in contact at the neutral configuration (see the module docstring).
    """
    model = robot.model
    geom = collision_model(robot, None)
    joint = [g.parentJoint for g in geom.geometryObjects]
    adjacent = [
        pin.CollisionPair(pair.first, pair.second)  # copies: removing shifts the vector
        for pair in geom.collisionPairs
        if len({joint[pair.first], joint[pair.second]}) == 1
        or model.parents[joint[pair.first]] == joint[pair.second]
        or model.parents[joint[pair.second]] == joint[pair.first]
    ]
    for pair in adjacent:
        geom.removeCollisionPair(pair)
    data, geometry_data = model.createData(), geom.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    pin.updateGeometryPlacements(model, data, geom, geometry_data)
    pin.computeCollisions(geom, geometry_data, False)
    resting = [
        pin.CollisionPair(pair.first, pair.second)
        for pair, result in zip(geom.collisionPairs, geometry_data.collisionResults, strict=True)
        if result.isCollision()
    ]
    for pair in resting:
        geom.removeCollisionPair(pair)
    return geom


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
