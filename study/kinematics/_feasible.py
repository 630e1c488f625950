"""Feasible configurations: joint limits, self-collision, the mounting plane, a tracker's view.

A configuration q (6,) is feasible when

(a) it is within the joint limits (the robot description's sampling limits, inside the
    URDF's);
(b) no two links collide: Pinocchio with coal on the URDF's collision meshes, every pair
    except those the SRDF disables;
(c) every link but the base and shoulder stays ``plane_margin_m`` (5 cm) above the
    mounting plane, z = 0 of the base frame. The test is on the collision meshes' vertices
    (the lowest point of a mesh is a vertex), not on link origins. The upper arm's shoulder
    housing turns in place at the shoulder's height (its bottom is 3 cm above the plane on
    a UR5, whatever q): its vertices within ``HOUSING_RADIUS_M`` of the shoulder-lift joint
    are exempt;
(d) optionally, no link touches an obstacle box (e.g. a conveyor), given in the base frame;

and, for a tracker at ``tracker_m`` (3,) in the base frame,

(e) the line of sight from the marker (the tool point) to the tracker passes through no
    link and no obstacle: a capsule of radius ``sight_radius_m`` from ``SIGHT_START_M``
    past the marker to the tracker, against the collision meshes (coal). The tool's own
    marker mount (a geometry without a mesh on the last joint) is left out;
(f) the marker's incidence angle, between the tool's z axis (the SMR's axis) and the
    direction to the tracker, is within ``incidence_deg`` (30° by default).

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
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from study.errors import ConfigError, RobotError

from ._collision import collision_pairs, pairs_rule
from ._dh import N_JOINTS

PLANE_MARGIN_M = 0.05
HOUSING_RADIUS_M = 0.1
INCIDENCE_DEG = 30.0
SIGHT_RADIUS_M = 0.005
#: The line of sight starts this far past the marker's centre (a 1.5" SMR has a 19 mm radius).
SIGHT_START_M = 0.02
#: How many draws per wanted pose ``sample_feasible`` makes at most before it gives up.
MAX_DRAWS_PER_POSE = 200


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


def _joint_axis(joint) -> np.ndarray:
    """The unit axis (3,) of a revolute joint, in its own frame."""
    name = joint.shortname()
    if name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return np.eye(3)["XYZ".index(name[-1])]
    if name == "JointModelRevoluteUnaligned":
        return np.asarray(joint.extract().axis, float)
    raise RobotError(f"joint {name}: the feasibility checker handles revolute joints only")


def _transform(placement: pin.SE3) -> coal.Transform3s:
    return coal.Transform3s(placement.rotation, placement.translation)


def _box_placement(box: Box, base_in_world: np.ndarray) -> pin.SE3:
    center = base_in_world[:3, :3] @ np.asarray(box.center_m, float) + base_in_world[:3, 3]
    return pin.SE3(base_in_world[:3, :3].copy(), center)


class FeasibilityChecker:
    """Tells which configurations q (N, 6) a cell can measure (see the module docstring).

    Args:
        robot: a :class:`study.kinematics.Robot` with collision meshes and an SRDF.
        plane_margin_m: clearance above z = 0 of the base frame, m.
        obstacle: an optional :class:`Box` in the base frame.
        tracker_m: (3,) the tracker's position in the base frame, m (None: no sight tests).
        incidence_deg: the marker's acceptance half-angle, degrees.
        sight_radius_m: radius of the line of sight's capsule, m.
        marker_in_tool_m: (3,) the marker's centre in the tool frame (default: its origin).
    """

    def __init__(
        self,
        robot,
        plane_margin_m: float = PLANE_MARGIN_M,
        obstacle: Box | None = None,
        tracker_m=None,
        incidence_deg: float = INCIDENCE_DEG,
        sight_radius_m: float = SIGHT_RADIUS_M,
        marker_in_tool_m=None,
    ):
        self.robot, self.plane_margin_m, self.obstacle = robot, plane_margin_m, obstacle
        self.incidence_deg, self.sight_radius_m = incidence_deg, sight_radius_m
        self.tracker_m = None if tracker_m is None else np.asarray(tracker_m, float).reshape(3)
        self.marker_in_tool_m = (
            np.zeros(3)
            if marker_in_tool_m is None
            else np.asarray(marker_in_tool_m, float).reshape(3)
        )
        model = robot.model
        self.lower_rad = np.maximum(robot.lower_rad, model.lowerPositionLimit)
        self.upper_rad = np.minimum(robot.upper_rad, model.upperPositionLimit)
        geom, self.srdf = collision_pairs(robot)
        self.geometry, self.geometry_data = geom, geom.createData()
        self.data = model.createData()
        self.links = [
            i for i, g in enumerate(geom.geometryObjects) if hasattr(g.geometry, "vertices")
        ]
        self._vertices = self._plane_vertices()
        self._placements = [model.jointPlacements[i].homogeneous for i in range(1, N_JOINTS + 1)]
        self._axes = [_joint_axis(model.joints[i]) for i in range(1, N_JOINTS + 1)]
        world_in_base = np.linalg.inv(robot.base_in_world)
        self._z_row = world_in_base[2]
        self._obstacle = None
        if obstacle is not None:
            shape = coal.Box(*map(float, obstacle.size_m))
            self._obstacle = (shape, _transform(_box_placement(obstacle, robot.base_in_world)))
        if self.tracker_m is not None:
            base = robot.base_in_world
            self._tracker_world = base[:3, :3] @ self.tracker_m + base[:3, 3]

    @property
    def description(self) -> str:
        """The tests made, in words (for ``plan.json``)."""
        out = (
            f"joint limits; self-collision (coal, {pairs_rule(self.srdf)}); "
            f"{self.plane_margin_m * 100:g} cm above the mounting plane"
        )
        if self.obstacle is not None:
            out += "; the obstacle box"
        if self.tracker_m is not None:
            out += f"; line of sight to the tracker, incidence within {self.incidence_deg:g} deg"
        return out

    def _plane_vertices(self) -> dict[int, np.ndarray]:
        """Per link geometry past the shoulder, the mesh vertices (V, 3) the plane test uses."""
        out: dict[int, np.ndarray] = {}
        for i in self.links:
            g = self.geometry.geometryObjects[i]
            if g.parentJoint <= 1:
                continue
            vertices = np.asarray(g.geometry.vertices(), float)
            vertices = vertices @ g.placement.rotation.T + g.placement.translation
            if g.parentJoint == 2:  # in joint 2's frame: drop the shoulder housing
                vertices = vertices[np.linalg.norm(vertices, axis=1) > HOUSING_RADIUS_M]
            out[g.parentJoint] = np.vstack([out.get(g.parentJoint, np.zeros((0, 3))), vertices])
        # The lowest point of a point set is on its convex hull: keep the hull's vertices.
        from scipy.spatial import ConvexHull

        return {joint: v[ConvexHull(v).vertices] for joint, v in out.items()}

    def joint_frames(self, q: np.ndarray) -> np.ndarray:
        """Shape (N, 6, 4, 4): the joint frames in the world for q (N, 6), in one NumPy batch.

        Each joint frame is its parent's, times its URDF placement, times the rotation q_i
        about the joint's axis (Rodrigues). ``tests/test_feasible.py`` checks it against
        Pinocchio's ``oMi``.
        """
        n = len(q)
        frames = np.empty((n, N_JOINTS, 4, 4))
        parent = np.broadcast_to(np.eye(4), (n, 4, 4))
        for i in range(N_JOINTS):
            axis = self._axes[i]
            c, s = np.cos(q[:, i])[:, None, None], np.sin(q[:, i])[:, None, None]
            k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            turn = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
            turn[:, :3, :3] = np.eye(3) + s * k + (1 - c) * (k @ k)
            frames[:, i] = parent @ self._placements[i] @ turn
            parent = frames[:, i]
        return frames

    def lowest_z(self, q: np.ndarray) -> np.ndarray:
        """Shape (N,): the lowest plane-tested vertex over the base's z = 0, for q (N, 6), m."""
        frames = self.joint_frames(q)
        low = np.full(len(q), np.inf)
        for joint, vertices in self._vertices.items():
            z_local = np.einsum("k,nkj->nj", self._z_row[:3], frames[:, joint - 1, :3, :3])
            offset = frames[:, joint - 1, :3, 3] @ self._z_row[:3] + self._z_row[3]
            low = np.minimum(low, np.min(z_local @ vertices.T, axis=1) + offset)
        return low

    def _hits(self, shape, transform: coal.Transform3s, skip_base: bool) -> bool:
        """Whether a coal shape placed in the world touches any link's mesh."""
        request, result = coal.CollisionRequest(), coal.CollisionResult()
        for i in self.links:
            if skip_base and self.geometry.geometryObjects[i].parentJoint == 0:
                continue
            result.clear()
            placement = _transform(self.geometry_data.oMg[i])
            if coal.collide(
                self.geometry.geometryObjects[i].geometry,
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
        """Test configurations q (N, 6), rad: a :class:`FeasibilityReport`.

        Args:
            q: shape (N, 6), the configurations, rad.
            short_circuit: skip the later tests of a configuration that failed one (the
                report then flags only its first failure: limits, plane, self-collision,
                obstacle, sight). Three times faster on uniform draws.
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if q.ndim != 2 or q.shape[1] != N_JOINTS:
            raise ConfigError(f"configurations: expected shape (N, {N_JOINTS}), found {q.shape}")
        n = len(q)
        in_limits = np.all((q >= self.lower_rad) & (q <= self.upper_rad), axis=1)
        collide, obstacle, blocked = (np.zeros(n, bool) for _ in range(3))
        incidence = np.full(n, np.nan)
        model, data, geom, gdata = self.robot.model, self.data, self.geometry, self.geometry_data
        low = self.lowest_z(q) < self.plane_margin_m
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
        return FeasibilityReport(
            in_limits, collide, low, obstacle, blocked, incidence, self.incidence_deg
        )

    def feasible(self, q: np.ndarray) -> np.ndarray:
        """Shape (N,) bool: which configurations q (N, 6) pass every test."""
        return self.check(q, short_circuit=True).feasible


def sample_feasible(robot, n: int, rng: np.random.Generator, checker=None) -> np.ndarray:
    """Draw n feasible configurations, uniform within the joint limits (rejection sampling).

    Args:
        robot: a :class:`study.kinematics.Robot` or :class:`study.kinematics.SerialRobot`.
        n: how many.
        rng: the generator (the same seed gives the same poses).
        checker: the tests (default: :class:`FeasibilityChecker` with its defaults; a
            serial arm's: :func:`study.kinematics.feasibility_checker`).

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
