"""The robot's meshes in the scene: Pinocchio's meshcat display, with normals computed here.

Meshes are taken only from files that :func:`study.kinematics.check_urdf` approved
(mesh extension, inside the URDF's package folders): any other is refused with
:class:`~study.errors.RobotError` before anything is drawn.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import meshcat

    from study.kinematics import Robot

import warnings
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

with warnings.catch_warnings():  # meshcat's server imports zmq.eventloop.ioloop, deprecated
    warnings.simplefilter("ignore", DeprecationWarning)
    from pinocchio.visualize import MeshcatVisualizer

from study.errors import RobotError
from study.kinematics import check_urdf

from ._inputs import SceneRobot
from ._meshes import ShadedMesh, crease_normals


class _RobotDrawing(MeshcatVisualizer):
    """Pinocchio's meshcat display, with every mesh re-sent with computed normals.

    Only meshes in ``approved`` (resolved paths) are drawn; any other is an error, and
    so is a geometry Pinocchio's display skips with a warning.
    """

    def __init__(self, model: pin.Model, geometry: pin.GeometryModel, approved: set[Path]):
        super().__init__(model, collision_model=None, visual_model=geometry)
        self.approved = approved
        self.failures: list[str] = []
        self.vertices: dict[str, np.ndarray] = {}  # geometry name -> (V, 3), mesh frame, unscaled

    def loadMeshFromFile(self, geometry_object):  # noqa: N802 (Pinocchio's name)
        """The mesh of ``geometry_object`` with crease normals, or None (a failure noted)."""
        path = Path(geometry_object.meshPath).resolve()
        if path not in self.approved:
            self.failures.append(
                f"mesh {geometry_object.meshPath!r} was not approved by check_urdf"
            )
            return None
        mesh = geometry_object.geometry
        if not isinstance(mesh, coal.BVHModelBase) or mesh.num_tris == 0:
            self.failures.append(f"mesh {geometry_object.meshPath!r} has no triangles")
            return None
        vertices = np.array(mesh.vertices(), dtype=float) / np.asarray(geometry_object.meshScale)
        self.vertices[geometry_object.name] = vertices
        triangles = [mesh.tri_indices(k) for k in range(mesh.num_tris)]
        faces = np.array([[t[0], t[1], t[2]] for t in triangles], dtype=np.int64)
        return ShadedMesh(*crease_normals(vertices, faces))


def geometry_model(robot: Robot) -> tuple[pin.GeometryModel, set[Path]]:
    """The robot's collision meshes as Pinocchio loads them, and the mesh files approved.

    Raises:
        RobotError: Pinocchio cannot load the meshes, or the URDF names a mesh that
            :func:`study.kinematics.check_urdf` did not approve.
    """
    urdf_path, package_dirs = Path(robot.spec.urdf_path), tuple(robot.spec.package_dirs)
    approved = {path.resolve() for path in check_urdf(urdf_path, package_dirs)}
    try:
        geometry = pin.buildGeomFromUrdf(
            robot.model,
            str(urdf_path),
            pin.GeometryType.COLLISION,
            package_dirs=[str(d) for d in package_dirs],
        )
    except (RuntimeError, ValueError) as error:
        raise RobotError(
            f"{urdf_path}: Pinocchio cannot load the collision meshes: {error}"
        ) from None
    for obj in geometry.geometryObjects:
        if isinstance(obj.geometry, coal.ShapeBase):  # a box, cylinder...: no file
            continue
        if Path(obj.meshPath).resolve() not in approved:
            raise RobotError(
                f"{urdf_path}: mesh {obj.meshPath!r} refused: check_urdf did not approve it"
            )
    return geometry, approved


def draw_robot(
    vis: meshcat.Visualizer,
    robot: Robot,
    geometry: pin.GeometryModel,
    approved: set[Path],
    posture: SceneRobot,
    node: str,
    color: int,
    opacity: float,
) -> list[np.ndarray]:
    """Draw the robot at ``posture`` under tree node ``node``, in colour 0xRRGGBB.

    Returns:
        Points the drawing covers (joint origins, mesh vertices), world frame, m.

    Raises:
        RobotError: a mesh was not approved, has no triangles, or Pinocchio skipped it.
    """
    drawing = _RobotDrawing(robot.model, geometry, approved)
    drawing.initViewer(viewer=vis)
    rgba = [((color >> s) & 0xFF) / 255.0 for s in (16, 8, 0)] + [opacity]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        drawing.loadViewerModel(rootNodeName=node, visual_color=rgba)
    skipped = [
        str(w.message).splitlines()[0] for w in caught if issubclass(w.category, UserWarning)
    ]
    if drawing.failures or skipped:
        problems = "; ".join(drawing.failures + skipped)
        raise RobotError(f"{robot.spec.urdf_path}: cannot draw the robot: {problems}")
    drawing.display(np.asarray(posture.q, dtype=float))
    extent = [m.translation for m in drawing.data.oMi]
    for k, obj in enumerate(geometry.geometryObjects):
        placement = drawing.visual_data.oMg[k]
        vertices = drawing.vertices.get(obj.name, np.zeros((1, 3))) * np.asarray(obj.meshScale)
        extent += list(vertices @ placement.rotation.T + placement.translation)
    return extent
