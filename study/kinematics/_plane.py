"""The mounting-plane test: the lowest vertex of a robot's collision meshes, for a batch of q.

Every link but those on the base and on the first joint stays ``clearance_m`` above the
plane z = ``plane_height_m`` of the base frame (a :class:`~study.kinematics.Workcell`).
The test is on the collision meshes' vertices (the lowest point of a mesh is a vertex of
its convex hull), not on link origins. The second moving link's vertices within
``housing_radius_m`` of its joint are exempt (a UR's shoulder housing turns in place at
the shoulder's height, 3 cm above the plane whatever q). The joint frames are computed in
one NumPy batch, revolute and prismatic joints about any axis, for any serial chain
(``model.parents[i] == i - 1``, as every robot of :mod:`study.kinematics` is).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from study.errors import RobotError

from ._workcell import Workcell


def joint_motion(joint) -> tuple[np.ndarray, str]:
    """The unit axis (3,) of a one-degree-of-freedom joint in its own frame, and its kind.

    Returns:
        The axis and ``"revolute"`` or ``"prismatic"``.

    Raises:
        RobotError: a joint that is neither revolute nor prismatic.
    """
    name = joint.shortname()
    for kind, letter in (("revolute", "R"), ("prismatic", "P")):
        if name in (f"JointModel{letter}X", f"JointModel{letter}Y", f"JointModel{letter}Z"):
            return np.eye(3)["XYZ".index(name[-1])], kind
    if name == "JointModelRevoluteUnaligned":
        return np.asarray(joint.extract().axis, float), "revolute"
    if name == "JointModelPrismaticUnaligned":
        return np.asarray(joint.extract().axis, float), "prismatic"
    raise RobotError(f"joint {name}: the feasibility checker handles revolute and prismatic joints")


class PlaneTest:
    """The lowest point of a robot's meshes over its mounting plane (module docstring).

    Args:
        robot: a robot of :mod:`study.kinematics` with a collision model.
        geometry: its collision model (:func:`study.kinematics.collision_pairs`).
        workcell: the plane (``plane_height_m`` not None).
    """

    def __init__(self, robot, geometry: pin.GeometryModel, workcell: Workcell):
        model = robot.model
        self.n = int(model.nq)
        height = workcell.plane_height_m
        self.height_m = 0.0 if height is None else height
        self.clearance_m = workcell.clearance_m
        self.housing_radius_m = workcell.housing_radius_m
        self._placements = [model.jointPlacements[i].homogeneous for i in range(1, self.n + 1)]
        self._motions = [joint_motion(model.joints[i]) for i in range(1, self.n + 1)]
        self._z_row = np.linalg.inv(robot.base_in_world)[2]
        self._vertices = self._plane_vertices(geometry)

    def _plane_vertices(self, geometry: pin.GeometryModel) -> dict[int, np.ndarray]:
        """Per joint past the first, the hull vertices (V, 3) of its meshes, in its frame."""
        out: dict[int, np.ndarray] = {}
        for g in geometry.geometryObjects:
            if g.parentJoint <= 1 or not hasattr(g.geometry, "vertices"):
                continue
            vertices = np.asarray(g.geometry.vertices(), float)
            vertices = vertices @ g.placement.rotation.T + g.placement.translation
            if g.parentJoint == 2 and self.housing_radius_m > 0:  # drop the shoulder housing
                vertices = vertices[np.linalg.norm(vertices, axis=1) > self.housing_radius_m]
            out[g.parentJoint] = np.vstack([out.get(g.parentJoint, np.zeros((0, 3))), vertices])
        from scipy.spatial import ConvexHull

        return {joint: v[ConvexHull(v).vertices] for joint, v in out.items()}

    def joint_frames(self, q: np.ndarray) -> np.ndarray:
        """Shape (N, n, 4, 4): the joint frames in the world for q (N, n), in one NumPy batch.

        Each joint frame is its parent's, times its URDF placement, times the joint's
        motion: the rotation q_i about its axis (Rodrigues), or the translation q_i along
        it. ``tests/kinematics/test_feasible.py`` checks it against Pinocchio's ``oMi``.
        """
        n = len(q)
        frames = np.empty((n, self.n, 4, 4))
        parent = np.broadcast_to(np.eye(4), (n, 4, 4))
        for i, (axis, kind) in enumerate(self._motions):
            motion = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
            if kind == "prismatic":
                motion[:, :3, 3] = q[:, i, None] * axis
            else:
                c, s = np.cos(q[:, i])[:, None, None], np.sin(q[:, i])[:, None, None]
                k = np.array(
                    [[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]]
                )
                motion[:, :3, :3] = np.eye(3) + s * k + (1 - c) * (k @ k)
            frames[:, i] = parent @ self._placements[i] @ motion
            parent = frames[:, i]
        return frames

    def lowest_z(self, q: np.ndarray) -> np.ndarray:
        """Shape (N,): the lowest tested vertex over the base's z = 0, for q (N, n), m."""
        frames = self.joint_frames(q)
        low = np.full(len(q), np.inf)
        for joint, vertices in self._vertices.items():
            z_local = np.einsum("k,nkj->nj", self._z_row[:3], frames[:, joint - 1, :3, :3])
            offset = frames[:, joint - 1, :3, 3] @ self._z_row[:3] + self._z_row[3]
            low = np.minimum(low, np.min(z_local @ vertices.T, axis=1) + offset)
        return low

    def too_low(self, q: np.ndarray) -> np.ndarray:
        """Shape (N,) bool: which q (N, n) bring a tested vertex within the clearance."""
        return self.lowest_z(q) - self.height_m < self.clearance_m
