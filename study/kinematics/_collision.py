"""The collision model of a robot from its URDF: meshes, and the pairs that are not tested.

The pairs of links an SRDF disables (``../srdf/<name>.srdf`` or beside the URDF, as
example-robot-data ships for the UR5 and the z1) are not tested. Without an SRDF
(example-robot-data's ``ur10`` and ``tiago_no_hand`` have none) the disabled pairs are made
as MoveIt's setup assistant makes them: the links of one joint or of adjacent joints (they
touch by construction) and the pairs in contact at the neutral configuration (the URDF's
resting pose). :func:`collision_pairs` picks the rule.

Example:
    >>> from study.kinematics import load_robot
    >>> geom, srdf = collision_pairs(load_robot("ur10"))
    >>> srdf is None, len(geom.collisionPairs)
    (True, 20)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pinocchio as pin

from study.errors import RobotError


def _declared_srdfs(urdf: Path) -> list[str]:
    """The SRDF names example-robot-data's loaders give for a URDF of this file name."""
    from example_robot_data.robots_loader import ROBOTS

    names = {
        loader.srdf_filename
        for loader in ROBOTS.values()
        if loader.urdf_filename == urdf.name and loader.srdf_filename
    }
    return sorted(names)


def srdf_path(robot) -> Path:
    """The SRDF beside the robot's URDF: ``../srdf/<name>.srdf`` (example-robot-data) or next to it.

    ``<name>`` is the robot's name, the URDF's stem, or the SRDF example-robot-data's
    loader declares for that URDF (``ur5_robot.urdf``: ``ur5.srdf``, whatever the robot
    file names the robot).

    Raises:
        RobotError: when there is none (then self-collision cannot be checked).
    """
    urdf = Path(robot.spec.urdf_path)
    names = list(dict.fromkeys([f"{robot.name}.srdf", f"{urdf.stem}.srdf", *_declared_srdfs(urdf)]))
    for folder in (urdf.parent.parent / "srdf", urdf.parent):
        for name in names:
            if (folder / name).is_file():
                return (folder / name).resolve()
    raise RobotError(
        f"{urdf}: no SRDF (looked for {' or '.join(names)} in ../srdf and beside it): "
        "the pairs of links that always touch cannot be told from collisions"
    )


def collision_model(robot: Any, srdf: Any) -> pin.GeometryModel:
    """The robot's collision meshes on its (reduced) model: every pair but the SRDF's (None: all).

    Raises:
        RobotError: the URDF's collision model cannot be built.
    """
    dirs = [str(p) for p in robot.spec.package_dirs]
    try:
        geom = pin.buildGeomFromUrdf(
            robot.model, str(robot.spec.urdf_path), pin.COLLISION, package_dirs=dirs
        )
    except (RuntimeError, ValueError) as error:
        raise RobotError(f"{robot.spec.urdf_path}: no collision model: {error}") from None
    geom.addAllCollisionPairs()
    if srdf is not None:
        pin.removeCollisionPairs(robot.model, geom, str(srdf))
    return geom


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


def collision_pairs(robot: Any) -> tuple[pin.GeometryModel, Path | None]:
    """The collision model with its SRDF's pairs disabled, or generated pairs without one.

    Returns:
        The model and the SRDF used (None: the pairs were generated).
    """
    try:
        srdf = srdf_path(robot)
    except RobotError:
        return generated_pairs(robot), None
    return collision_model(robot, srdf), srdf


def pairs_rule(srdf: Path | None) -> str:
    """Which pairs are not tested, in words (for ``plan.json`` and messages)."""
    if srdf is not None:
        return f"pairs of {srdf.name} disabled"
    return (
        "no SRDF: the pairs of adjacent links and those in contact at the neutral "
        "configuration disabled, as MoveIt's setup assistant does"
    )
