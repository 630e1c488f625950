"""Feasible configurations, for every arm: joint limits, self-collision, and the cell where declared.

A configuration q (n,) of any robot of :mod:`study.kinematics` is feasible when

(a) it is within the joint limits (the robot description's sampling limits, inside the
    URDF's);
(b) where the robot has a collision model (its URDF's meshes; a robot built from its D-H
    table has none, and the description says so), no two links collide: Pinocchio with
    coal, every pair except those the SRDF disables, or without an SRDF the generated
    pairs (:func:`study.kinematics.collision_pairs`);
(c) where the robot file declares a mounting plane (``[workcell] plane_height_m``, see
    :mod:`study.kinematics._workcell`), every link but the base and the first joint's
    stays ``clearance_m`` above it, tested on the meshes' vertices
    (:class:`study.kinematics._plane.PlaneTest`);
(d) optionally, no link touches an obstacle box (e.g. a conveyor), given in the base frame;

and, for a tracker (``[workcell] tracker_position_m``, or ``tracker_m``) in the base frame,

(e) the line of sight from the marker (the tool point) to the tracker passes through no
    link and no obstacle: a capsule of radius ``sight_radius_m`` from ``SIGHT_START_M``
    past the marker to the tracker, against the collision meshes (coal). The tool's own
    marker mount (a geometry without a mesh on the last joint) is left out;
(f) the marker's incidence angle, between the tool's z axis (the SMR's axis) and the
    direction to the tracker, is within ``incidence_deg`` (30° by default).

The UR files of ``robots/`` declare their plane (z = 0, 5 cm, the shoulder housing's
0.1 m exempt); a robot file without ``[workcell]`` gets (a) and (b) only.

Example:
    >>> import numpy as np
    >>> from study.kinematics import load_robot
    >>> robot = load_robot("ur5")
    >>> checker = FeasibilityChecker(robot)
    >>> q = np.array([[0.0, -1.57, 0.0, -1.57, 0.0, 0.0], [0.0, 0.0, 3.0, 0.0, 0.0, 0.0]])
    >>> checker.feasible(q).tolist()
    [True, False]
    >>> poses = sample_feasible(robot, 5, np.random.default_rng(0))
    >>> poses.shape, bool(checker.feasible(poses).all())
    ((5, 6), True)
    >>> z1 = FeasibilityChecker(load_robot("z1"))
    >>> z1.self_collision, z1.plane is None
    (True, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from study.errors import ConfigError, RobotError

from ._collision import collision_pairs, pairs_rule
from ._plane import PlaneTest
from ._workcell import Workcell

SIGHT_RADIUS_M = 0.005
#: The line of sight starts this far past the marker's centre (a 1.5" SMR has a 19 mm radius).
SIGHT_START_M = 0.02
#: How many draws per wanted pose ``sample_feasible`` makes at most before it gives up.
MAX_DRAWS_PER_POSE = 200
#: What the reports say where a robot has no collision model.
NO_COLLISION_MODEL = "self-collision not checked: the robot has no collision model"


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in the base frame: centre and full edge lengths (3,), m."""

    center_m: tuple[float, float, float]
    size_m: tuple[float, float, float]

    def __post_init__(self):
        if len(self.center_m) != 3 or len(self.size_m) != 3 or min(self.size_m) <= 0:
            raise ConfigError(f"obstacle box {self}: expected 3 centre values and 3 sizes > 0")


@dataclass(frozen=True)
class FeasibilityReport:
    """Why each of N configurations is or is not feasible (each array shape (N,)).

    ``incidence_deg`` is NaN and ``sight_blocked`` False where no tracker was given.
    """

    in_limits: np.ndarray
    self_collision: np.ndarray
    below_plane: np.ndarray
    obstacle_collision: np.ndarray
    sight_blocked: np.ndarray
    incidence_deg: np.ndarray
    incidence_limit_deg: float

    @property
    def feasible(self) -> np.ndarray:
        """Shape (N,) bool."""
        bad_angle = np.nan_to_num(self.incidence_deg, nan=0.0) > self.incidence_limit_deg
        return (
            self.in_limits
            & ~self.self_collision
            & ~self.below_plane
            & ~self.obstacle_collision
            & ~self.sight_blocked
            & ~bad_angle
        )

    def fractions(self) -> dict[str, float]:
        """The fraction of the configurations failing each test, and the feasible fraction."""
        bad_angle = np.nan_to_num(self.incidence_deg, nan=0.0) > self.incidence_limit_deg
        return {
            "outside_limits": float(np.mean(~self.in_limits)),
            "self_collision": float(np.mean(self.self_collision)),
            "below_plane": float(np.mean(self.below_plane)),
            "obstacle_collision": float(np.mean(self.obstacle_collision)),
            "sight_blocked": float(np.mean(self.sight_blocked)),
            "incidence": float(np.mean(bad_angle)),
            "feasible": float(np.mean(self.feasible)),
        }


def _transform(placement: pin.SE3) -> coal.Transform3s:
    return coal.Transform3s(placement.rotation, placement.translation)


def _box_placement(box: Box, base_in_world: np.ndarray) -> pin.SE3:
    center = base_in_world[:3, :3] @ np.asarray(box.center_m, float) + base_in_world[:3, 3]
    return pin.SE3(base_in_world[:3, :3].copy(), center)


def _refuse_without_meshes(robot, cell: Workcell | None, obstacle, tracker_m) -> None:
    """Refuse the tests that need collision meshes on a robot without them.

    Raises:
        RobotError: a plane, an obstacle or a tracker asked for.
    """
    asked = [
        what
        for what, wanted in (
            ("the mounting plane", cell is not None and cell.plane_height_m is not None),
            ("an obstacle", obstacle is not None),
            ("a tracker's line of sight", tracker_m is not None),
        )
        if wanted
    ]
    if asked:
        raise RobotError(
            f"{robot.spec.source}: robot {robot.name!r} has no collision model (built "
            f"from its D-H table): {', '.join(asked)} cannot be tested; "
            "remove it or describe the robot by its URDF"
        )


class FeasibilityChecker:
    """Tells which configurations q (N, n) of any arm a cell can measure (module docstring).

    Args:
        robot: a robot of :mod:`study.kinematics` (its ``workcell`` and
            ``has_collision_model`` say which tests apply).
        workcell: the cell (default: the robot file's ``[workcell]``, None if it has none).
        obstacle: an optional :class:`Box` in the base frame.
        tracker_m: (3,) a tracker's position in the base frame, m (default: the workcell's;
            None there too: no sight tests).
        incidence_deg: the marker's acceptance half-angle, degrees (default: the workcell's).
        sight_radius_m: radius of the line of sight's capsule, m.
        marker_in_tool_m: (3,) the marker's centre in the tool frame (default: its origin).

    Raises:
        RobotError: a plane, an obstacle or a tracker for a robot without a collision model.
    """

    def __init__(
        self,
        robot,
        workcell: Workcell | None = None,
        obstacle: Box | None = None,
        tracker_m=None,
        incidence_deg: float | None = None,
        sight_radius_m: float = SIGHT_RADIUS_M,
        marker_in_tool_m=None,
    ):
        self.robot, self.obstacle = robot, obstacle
        cell = self.workcell = robot.workcell if workcell is None else workcell
        if tracker_m is None and cell is not None:
            tracker_m = cell.tracker_position_m
        if incidence_deg is None:
            incidence_deg = Workcell().incidence_deg if cell is None else cell.incidence_deg
        self.incidence_deg, self.sight_radius_m = incidence_deg, sight_radius_m
        self.tracker_m = None if tracker_m is None else np.asarray(tracker_m, float).reshape(3)
        self.marker_in_tool_m = (
            np.zeros(3)
            if marker_in_tool_m is None
            else np.asarray(marker_in_tool_m, float).reshape(3)
        )
        model = robot.model
        self.n_joints = int(model.nq)
        self.lower_rad = np.maximum(robot.lower_rad, model.lowerPositionLimit)
        self.upper_rad = np.minimum(robot.upper_rad, model.upperPositionLimit)
        self.data = model.createData()
        self.geometry: pin.GeometryModel | None = None
        self.srdf, self.links, self.plane = None, [], None
        if not robot.has_collision_model:
            _refuse_without_meshes(robot, cell, obstacle, self.tracker_m)
            return
        geom, self.srdf = collision_pairs(robot)
        self.geometry, self.geometry_data = geom, geom.createData()
        self._objects = list(geom.geometryObjects)
        self.links = [i for i, g in enumerate(self._objects) if hasattr(g.geometry, "vertices")]
        if cell is not None and cell.plane_height_m is not None:
            self.plane = PlaneTest(robot, geom, cell)
        self._obstacle = None
        if obstacle is not None:
            shape = coal.Box(*map(float, obstacle.size_m))
            self._obstacle = (shape, _transform(_box_placement(obstacle, robot.base_in_world)))
        if self.tracker_m is not None:
            base = robot.base_in_world
            self._tracker_world = base[:3, :3] @ self.tracker_m + base[:3, 3]

    @property
    def self_collision(self) -> bool:
        """Whether self-collision is tested (not on a robot without a collision model)."""
        return self.geometry is not None

    @property
    def description(self) -> str:
        """The tests made, in words (for ``plan.json`` and messages)."""
        if self.geometry is None:
            return f"joint limits; {NO_COLLISION_MODEL}"
        out = f"joint limits; self-collision (coal, {pairs_rule(self.srdf)})"
        if self.plane is not None:
            out += f"; {self.plane.clearance_m * 100:g} cm above the mounting plane"
            if self.plane.height_m != 0:
                out += f" (z = {self.plane.height_m:g} m)"
        if self.obstacle is not None:
            out += "; the obstacle box"
        if self.tracker_m is not None:
            out += f"; line of sight to the tracker, incidence within {self.incidence_deg:g} deg"
        return out

    def _hits(self, shape, transform: coal.Transform3s, skip_base: bool) -> bool:
        """Whether a coal shape placed in the world touches any link's mesh."""
        request, result = coal.CollisionRequest(), coal.CollisionResult()
        for i in self.links:
            if skip_base and self._objects[i].parentJoint == 0:
                continue
            result.clear()
            placement = _transform(self.geometry_data.oMg[i])
            if coal.collide(
                self._objects[i].geometry,
                placement,
                shape,
                transform,
                request,
                result,
            ):
                return True
        return False

    def _sight(self) -> tuple[bool, float]:
        """(blocked, incidence in degrees) for the current placements and the tracker."""
        tool = self.data.oMf[self.robot.tool_frame_id]
        marker = tool.rotation @ self.marker_in_tool_m + tool.translation
        towards = self._tracker_world - marker
        distance = float(np.linalg.norm(towards))
        u = towards / distance
        incidence = float(np.degrees(np.arccos(np.clip(tool.rotation[:, 2] @ u, -1.0, 1.0))))
        length = distance - SIGHT_START_M
        if length <= 0:
            return True, incidence
        # A capsule along its local z: a rotation taking z onto u, centred on the segment.
        rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), u).matrix()
        center = marker + u * (SIGHT_START_M + length / 2)
        capsule = coal.Capsule(self.sight_radius_m, length)
        transform = coal.Transform3s(rotation, center)
        blocked = self._hits(capsule, transform, skip_base=False)
        if not blocked and self._obstacle is not None:
            request, result = coal.CollisionRequest(), coal.CollisionResult()
            blocked = coal.collide(capsule, transform, *self._obstacle, request, result)
        return bool(blocked), incidence

    def check(self, q: np.ndarray, short_circuit: bool = False) -> FeasibilityReport:
        """Test configurations q (N, n), rad (m for a prismatic joint): a :class:`FeasibilityReport`.

        Args:
            q: shape (N, n), the configurations.
            short_circuit: skip the later tests of a configuration that failed one (the
                report then flags only its first failure: limits, plane, self-collision,
                obstacle, sight). Three times faster on uniform draws.
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if q.ndim != 2 or q.shape[1] != self.n_joints:
            raise ConfigError(
                f"configurations: expected shape (N, {self.n_joints}), found {q.shape}"
            )
        n = len(q)
        in_limits = np.all((q >= self.lower_rad) & (q <= self.upper_rad), axis=1)
        collide, obstacle, blocked = (np.zeros(n, bool) for _ in range(3))
        incidence = np.full(n, np.nan)
        low = np.zeros(n, bool) if self.plane is None else self.plane.too_low(q)
        report = (in_limits, collide, low, obstacle, blocked, incidence, self.incidence_deg)
        if self.geometry is None:  # no collision model: the joint limits only
            return FeasibilityReport(*report)
        model, data, geom, gdata = self.robot.model, self.data, self.geometry, self.geometry_data
        for k, qk in enumerate(q):
            if short_circuit and (not in_limits[k] or low[k]):
                continue
            pin.forwardKinematics(model, data, qk)
            pin.updateGeometryPlacements(model, data, geom, gdata)
            collide[k] = pin.computeCollisions(geom, gdata, True)
            if short_circuit and collide[k]:
                continue
            if self._obstacle is not None:
                obstacle[k] = self._hits(*self._obstacle, skip_base=True)
            if self.tracker_m is not None and not (short_circuit and obstacle[k]):
                pin.updateFramePlacement(model, data, self.robot.tool_frame_id)
                blocked[k], incidence[k] = self._sight()
        return FeasibilityReport(*report)

    def feasible(self, q: np.ndarray) -> np.ndarray:
        """Shape (N,) bool: which configurations q (N, n) pass every test."""
        return self.check(q, short_circuit=True).feasible


def sample_feasible(robot, n: int, rng: np.random.Generator, checker=None) -> np.ndarray:
    """Draw n feasible configurations, uniform within the joint limits (rejection sampling).

    Args:
        robot: a robot of :mod:`study.kinematics`.
        n: how many.
        rng: the generator (the same seed gives the same poses).
        checker: the tests (default: :class:`FeasibilityChecker` of the robot, its file's
            ``[workcell]`` included).

    Returns:
        Shape (n, n_joints), rad (m for a prismatic joint), in the order drawn.

    Raises:
        ConfigError: when fewer than n are found in ``MAX_DRAWS_PER_POSE * n`` draws.
    """
    checker = checker or FeasibilityChecker(robot)
    n_joints = len(checker.lower_rad)
    found: list[np.ndarray] = []
    count, draws, rate = 0, 0, 0.25
    while count < n:
        batch = max(64, int(1.2 * (n - count) / rate))
        if draws >= MAX_DRAWS_PER_POSE * max(n, 1):
            raise ConfigError(
                f"only {count} of {n} feasible configurations in {draws} draws: "
                "the limits, the plane, the obstacle or the tracker leave too little room"
            )
        q = rng.uniform(checker.lower_rad, checker.upper_rad, size=(batch, n_joints))
        draws += batch
        keep = q[checker.feasible(q)][: n - count]
        found.append(keep)
        count += len(keep)
        rate = max(count / draws, 0.01)
    return np.vstack(found) if found else np.zeros((0, n_joints))
