"""A 3-D scene of the robot, its tool frames, targets and magnified position errors.

:func:`write_scene` writes ONE self-contained HTML page: meshcat's static viewer with
its JavaScript inlined, every mesh, colour and camera setting embedded as ``data:``
URLs, and a legend drawn in plain HTML. The page opens offline in any browser with
WebGL and loads nothing else (no script, style, font or image URL).

What the page shows, as meshcat tree nodes (the tree is in the "Open Controls" panel):

* ``robots/<label>``: the robot at each posture, drawn with the URDF's collision
  meshes (the ``.stl`` set of the UR5 in example-robot-data, whose facet normals are
  all zero, hence black in meshcat): the triangles Pinocchio loaded are re-sent with
  normals computed here, smooth up to a crease angle of 35 degrees.
* ``frames/<label>``: a tool frame as an RGB triad (x red, y green, z blue) with a
  sphere of the frame's colour at its origin; where several frames nearly coincide
  (within 3 cm), the first one's sphere is small and opaque and the next ones' larger
  and translucent: concentric halos.
* ``targets``: a sphere at each target; ``errors``: a tube from each target to
  ``target + magnify * (reached - target)`` ending in a small ball, the factor stated
  in the legend ("errors x100"); ``ellipsoids``: optionally, each target's 95%
  uncertainty ellipsoid (its predicted position covariance), magnified as stated.
  Frames, targets and errors are drawn over the robot (no depth test): they sit in
  or under the tool flange.
* ``points``: an optional point cloud.

Positions are given in the robot's base frame (``robot.base_frame``, m) and drawn in
the Pinocchio world frame of the URDF: ``p_world = robot.base_in_world @ p_base``.
The camera looks at the centre of the scene (meshes, frames, targets, error tips,
points) from 50 degrees beside the targets' direction and 20 degrees above, from far
enough to see all of it; drag to orbit, right-drag to pan, wheel to zoom.

Meshes are taken only from files that :func:`study.kinematics.check_urdf` approved (mesh
extension, inside the URDF's package folders): any other is refused with
:class:`~study.errors.RobotError` before anything is written. The page is written
atomically (:func:`study.export.output_file`) and is deterministic: meshcat's random
object ids are replaced by ids numbered in drawing order, so the same inputs give the
same bytes.

:func:`study.viz.screenshot` renders a page to PNG with Debian's ``chromium``
(headless, WebGL on SwiftShader, host names unresolvable); :func:`study.viz.demo_scene`
gives the inputs of the scene in ``docs/images/scene.png`` (made by
``python docs/make_screenshots.py``).

Example:
    >>> import tempfile
    >>> from pathlib import Path
    >>> from study import load_robot
    >>> from study.viz import demo_scene, external_urls
    >>> robot = load_robot("ur5")
    >>> scene = demo_scene(robot)
    >>> [p.label for p in scene["postures"]], [f.label for f in scene["frames"]]
    (['A (compensated)', 'B'], ['nominal', 'calibrated', 'true'])
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     page = write_scene(Path(folder) / "scene.html", robot, **scene)
    ...     html = page.read_text(encoding="utf-8")
    >>> external_urls(html)
    []
    >>> "errors &times;100" in html
    True
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from study.kinematics import Robot

import html as html_lib
import os
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

with warnings.catch_warnings():  # meshcat's server imports zmq.eventloop.ioloop, deprecated
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg

from study.errors import OutputError
from study.export import output_file

from ._framing import camera_script, frame_camera, scene_direction
from ._inputs import (
    SceneFrame,
    SceneMarker,
    SceneRobot,
    check_points,
    check_postures,
    node_names,
    to_world,
)
from ._legend import (
    AXIS_COLORS,
    ELLIPSOID_COLOR,
    ERROR_COLOR,
    GRID_CELL_M,
    MARKER_COLOR,
    POINT_COLOR,
    TARGET_COLOR,
    legend,
    posture_colors,
)
from ._meshes import ShadedMesh, arrows, ellipsoids, merge, overlay, sphere, spheres, tube
from ._page import StaticWindow
from ._robot import draw_robot, geometry_model

HALO_M = 0.03  # frames whose origins are closer than this are drawn as concentric halos
AXIS_M, AXIS_RADIUS_M = 0.1, 0.004  # a tool frame's triad
TARGET_RADIUS_M, ERROR_RADIUS_M = 0.009, 0.0035
POINT_SIZE_M = 0.006
MARKER_RADIUS_M, MARKER_STEM_RADIUS_M = 0.006, 0.002  # a fitted marker: ball and stem, to scale
_CYLINDER_TO_AXIS = (  # meshcat cylinders lie along y: turn them onto x, y, z
    np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
    np.eye(3),
    np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
)


def write_scene(
    path: str | os.PathLike,
    robot: Robot,
    postures: Sequence[SceneRobot],
    frames: Sequence[SceneFrame] = (),
    targets_m: np.ndarray | None = None,
    reached_m: np.ndarray | None = None,
    magnify: float = 100.0,
    points_m: np.ndarray | None = None,
    point_colors: np.ndarray | None = None,
    title: str = "",
    covariances_m2: np.ndarray | None = None,
    ellipsoid_magnify: float | None = None,
    markers: Sequence[SceneMarker] = (),
    error_label: str = "errors",
) -> Path:
    """Write a self-contained HTML page showing the robot, tool frames, targets and errors.

    Args:
        path: the ``.html`` file to write (atomically, replacing); its folder must exist.
        robot: a :class:`study.kinematics.Robot`; its URDF's collision meshes are drawn.
        postures: robot postures, nodes ``robots/<label>`` (the first opaque, others not).
        frames: tool frames to draw as RGB triads, nodes ``frames/<label>``.
        targets_m: target positions in the base frame, shape (K, 3), m.
        reached_m: per target, a measured (or the simulated truth's) position against the
            predicted target, base frame, (K, 3), m; drawn ``magnify`` times from the target.
            Never a fitted marker's offset: that is drawn with ``markers``.
        magnify: the factor applied to the errors (stated in the legend), > 0.
        points_m: an optional point cloud in the base frame, shape (N, 3), m.
        point_colors: RGB in [0, 1] of each point, shape (N, 3) (default light grey).
        title: a line at the top of the legend and the page's title.
        covariances_m2: per target, its position's covariance (K, 3, 3), m²: a 95% ellipsoid.
        ellipsoid_magnify: the 95% ellipsoids' factor (default: magnify).
        markers: fitted markers (:class:`SceneMarker`), drawn on the tool to scale.
        error_label: what the arrows are, for the legend (``"errors"``).

    Returns:
        ``path``, as a :class:`~pathlib.Path`.

    Raises:
        RobotError: a mesh :func:`study.kinematics.check_urdf` refuses, or cannot draw.
        OutputError: the page cannot be written.
        ValueError: an argument has the wrong shape or a non-finite value.
    """
    path, postures, frames, markers = Path(path), list(postures), list(frames), list(markers)
    check_postures(robot, postures, frames, markers)
    targets, reached, points, colors = check_points(targets_m, reached_m, magnify, points_m, point_colors)  # fmt: skip
    base_in_world = np.asarray(robot.base_in_world, dtype=float)
    vis = meshcat.Visualizer(window=StaticWindow())
    palette = posture_colors(len(postures))
    extent = [base_in_world[:3, 3], *_draw_postures(vis, robot, postures, palette)]
    origins = _draw_frames(vis, base_in_world, frames) + _draw_markers(vis, base_in_world, markers)
    targets_world, errors_m, drawn = _draw_targets(vis, base_in_world, targets, reached, magnify)
    sizes = _draw_ellipsoids(vis, base_in_world, targets, covariances_m2, factor := float(ellipsoid_magnify or magnify))  # fmt: skip
    extent += origins + drawn + _draw_points(vis, base_in_world, points, colors)
    toward = scene_direction(base_in_world, targets_world, origins)
    script = camera_script(vis, *frame_camera(np.array(extent), toward, base_in_world))
    n_targets, n_points = (0 if a is None else len(a) for a in (targets, points))
    key = legend(title, postures, palette, frames, n_targets, (errors_m, magnify, error_label), n_points, (sizes, factor), markers)  # fmt: skip
    return _save(path, _page(vis, title, key + script))


def _draw_postures(vis, robot, postures: list[SceneRobot], palette) -> list[np.ndarray]:
    """The grid, then the robot at each posture in its colour; returns the points drawn.

    The meshes are checked (:func:`geometry_model`) before meshcat gets any command.
    """
    geometry, approved = geometry_model(robot) if postures else (None, set())
    base_in_world = np.asarray(robot.base_in_world, dtype=float)
    _draw_grid(vis, base_in_world)
    extent: list[np.ndarray] = []
    names = node_names([p.label for p in postures])
    for posture, name, (color, opacity) in zip(postures, names, palette, strict=True):
        node = f"robots/{name}"
        extent += draw_robot(vis, robot, geometry, approved, posture, node, color, opacity)
    return extent


def _draw_grid(vis, base_in_world: np.ndarray) -> None:
    """Draw meshcat's grid in the base's xy plane, cells of :data:`GRID_CELL_M`; no world axes."""
    grid = np.diag([GRID_CELL_M / 0.5] * 3 + [1.0])
    grid[:3, :3] = base_in_world[:3, :3] @ grid[:3, :3]
    grid[:3, 3] = base_in_world[:3, 3]
    vis["/Grid"].set_transform(grid)
    vis["/Axes"].set_property("visible", False)  # the world's axes: the base frame is turned


def _draw_frames(vis, base_in_world: np.ndarray, frames: list[SceneFrame]) -> list[np.ndarray]:
    """Each frame as an RGB triad with a sphere at its origin; returns the origins, world, m.

    A frame whose origin is within :data:`HALO_M` of earlier ones gets a larger and more
    translucent sphere: concentric halos.
    """
    origins: list[np.ndarray] = []
    for frame, name in zip(frames, node_names([f.label for f in frames]), strict=True):
        node = vis[f"frames/{name}"]
        frame_in_world = base_in_world @ np.asarray(frame.pose_in_base, dtype=float)
        node.set_transform(frame_in_world)
        origins.append(frame_in_world[:3, 3])
        for k, axis in enumerate("xyz"):
            placement = np.eye(4)
            placement[:3, :3] = _CYLINDER_TO_AXIS[k]
            placement[:3, 3] = np.eye(3)[k] * AXIS_M / 2.0
            node[axis].set_object(mg.Cylinder(AXIS_M, AXIS_RADIUS_M), overlay(AXIS_COLORS[k]))
            node[axis].set_transform(placement)
        # rank: how many earlier frames share this origin (within HALO_M): halo number
        rank = sum(np.linalg.norm(o - frame_in_world[:3, 3]) < HALO_M for o in origins[:-1])
        radius, opacity = 0.008 + 0.005 * rank, (1.0 if rank == 0 else max(0.5 - 0.1 * rank, 0.2))
        node["origin"].set_object(mg.Sphere(radius), overlay(frame.color, opacity))
    return origins


def _draw_markers(vis, base_in_world: np.ndarray, markers: list[SceneMarker]) -> list[np.ndarray]:
    """Each marker as a sphere on a stem from its tool frame's origin, to scale; returns the points."""
    drawn: list[np.ndarray] = []
    for marker, name in zip(markers, node_names([m.label for m in markers]), strict=True):
        point, origin = to_world(base_in_world, np.array([marker.point_m, marker.tool_origin_m]))
        ball, normals, faces = sphere(MARKER_RADIUS_M)
        parts = [(ball + point, normals, faces)]
        if np.linalg.norm(point - origin) > MARKER_RADIUS_M:
            parts.append(tube(origin, point, MARKER_STEM_RADIUS_M))
        vis[f"markers/{name}"].set_object(ShadedMesh(*merge(parts)), overlay(MARKER_COLOR))
        drawn += [point, origin]
    return drawn


def _draw_targets(vis, base_in_world, targets, reached, magnify: float):
    """Spheres at the targets and, with ``reached``, the magnified errors as arrows.

    Returns:
        ``(targets_world, errors_m, drawn)``: the targets (K, 3) in the world frame, the
        error of each (K,), m, and the points drawn (world, m); None, None, [] without
        targets.
    """
    if targets is None:
        return None, None, []
    targets_world = to_world(base_in_world, targets)
    vis["targets"].set_object(
        ShadedMesh(*spheres(targets_world, TARGET_RADIUS_M)), overlay(TARGET_COLOR)
    )
    drawn = list(targets_world)
    errors_m = None
    if reached is not None:
        errors_m = np.linalg.norm(reached - targets, axis=1)
        tips_world = to_world(base_in_world, targets + magnify * (reached - targets))
        vis["errors"].set_object(
            ShadedMesh(*arrows(targets_world, tips_world, ERROR_RADIUS_M)), overlay(ERROR_COLOR)
        )
        drawn += list(tips_world)
    return targets_world, errors_m, drawn


def _draw_ellipsoids(vis, base_in_world, targets, covariances, factor: float):
    """The 95% ellipsoids of the targets' covariances (K, 3, 3), m², magnified by ``factor``.

    Each is {e : eᵀ Σ⁻¹ e ≤ χ²₃(0.95)} about its target: semi-axes √(χ²₃(0.95)·λ) along
    Σ's eigenvectors (:func:`study.calibration.ellipsoid_axes`), times ``factor``.

    Returns:
        The largest semi-axis of each (K,), m, unmagnified; None without covariances.

    Raises:
        ValueError: covariances without targets, of another shape, not finite, or a
            factor that is not > 0.
    """
    if covariances is None:
        return None
    from study.calibration import ellipsoid_axes

    covariances = np.asarray(covariances, dtype=float)
    if targets is None or covariances.shape != (len(targets), 3, 3):
        raise ValueError("covariances_m2: expected shape (K, 3, 3), one per target of targets_m")
    if not (np.all(np.isfinite(covariances)) and np.isfinite(factor) and factor > 0):
        raise ValueError("covariances_m2 must be finite and ellipsoid_magnify > 0")
    radii, axes = ellipsoid_axes(covariances)
    rotation = base_in_world[:3, :3]
    mesh = ellipsoids(to_world(base_in_world, targets), factor * radii, rotation @ axes)
    vis["ellipsoids"].set_object(ShadedMesh(*mesh), overlay(ELLIPSOID_COLOR, 0.45))
    return radii.max(axis=1)


def _draw_points(vis, base_in_world, points, colors) -> list[np.ndarray]:
    """The point cloud (light grey, or ``colors``); returns its points, world, m."""
    if points is None or not len(points):
        return []
    points_world = to_world(base_in_world, points)
    rgb = np.tile(POINT_COLOR, (len(points), 1)) if colors is None else colors
    cloud = mg.PointsGeometry(points_world.T.astype(np.float32), color=rgb.T.astype(np.float32))
    vis["points"].set_object(cloud, mg.PointsMaterial(size=POINT_SIZE_M))
    return list(points_world)


def _page(vis, title: str, body_end: str) -> str:
    """The static page of meshcat, titled, with ``body_end`` (legend, camera) before ``</body>``."""
    page = vis.static_html()
    page = page.replace(
        "<title>MeshCat</title>", f"<title>{html_lib.escape(title or 'robot scene')}</title>", 1
    )
    return page.replace("</body>", body_end + "</body>", 1)


def _save(path: Path, page: str) -> Path:
    """Write ``page`` (UTF-8) to ``path`` atomically (its folder must exist); return ``path``.

    Raises:
        OutputError: the folder is missing, ``path`` is a folder, or the OS refuses.
    """
    if not path.parent.is_dir():
        raise OutputError(f"{path}: cannot write the scene: folder {path.parent} does not exist")
    try:
        with output_file(path, force=True) as temporary:
            temporary.write_text(page, encoding="utf-8")
    except OSError as error:
        raise OutputError(f"{path}: cannot write the scene: {error.strerror}") from None
    return path
