"""Where the scene's camera stands and what it looks at.

The camera looks at the centre of the scene (meshes, frames, targets, error tips,
points) from :data:`CAMERA_AZIMUTH_DEG` beside the targets' direction (about the base
z axis) and :data:`CAMERA_ELEVATION_DEG` above, from far enough that the scene fills
90 % of meshcat's field of view.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import meshcat

import numpy as np

from ._meshes import unit

CAMERA_FOV_DEG = 75.0  # meshcat's default perspective camera
CAMERA_ELEVATION_DEG = 20.0
CAMERA_AZIMUTH_DEG = 50.0  # from the mean direction of the targets, about the base z axis


def camera_script(
    vis: meshcat.Visualizer, center_world: np.ndarray, offset_world: np.ndarray
) -> str:
    """Point meshcat's default camera from ``center + offset`` at ``center`` (world, m).

    meshcat draws its z-up world in a y-up three.js scene turned by Rx(-90 deg), and
    hangs the camera ``/Cameras/default/rotated/<object>`` under Rx(+90 deg): the
    camera's own coordinates are the three.js ones, ``(x, z, -y)`` of the world. Its
    position is a meshcat property; the point its orbit controls look at and turn about
    is not (meshcat 0.3 has no command for it) and is set by the one line of JavaScript
    returned here.

    Args:
        vis: the :class:`meshcat.Visualizer`.
        center_world: the point looked at, shape (3,), world frame, m.
        offset_world: the camera's position from ``center_world``, shape (3,), m.

    Returns:
        A ``<script>`` element, to put at the end of the page's body.
    """
    to_three = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    position = to_three @ (center_world + offset_world)
    vis["/Cameras/default"].set_transform(np.eye(4))
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(v) for v in position])
    target = ",".join(f"{v:.6f}" for v in to_three @ center_world)
    return (
        "<script>\n(function(){if(typeof viewer==='undefined'){return;}"
        f"viewer.controls.target.set({target});"
        "viewer.controls.update();viewer.set_dirty();})();\n</script>\n"
    )


def frame_camera(
    points_world: np.ndarray, toward_world: np.ndarray, base_in_world: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The camera's centre of view and its offset from it, both (3,), world, m.

    Args:
        points_world: what must be seen, shape (N, 3), world frame, m.
        toward_world: the direction the scene lies in from the base, shape (3,).
        base_in_world: the robot's base frame in the world, shape (4, 4).

    Returns:
        ``(center, offset)``: the camera stands at ``center + offset``.
    """
    low, high = points_world.min(axis=0), points_world.max(axis=0)
    center = 0.5 * (low + high)
    radius = max(float(np.max(np.linalg.norm(points_world - center, axis=1))) + 0.02, 0.3)
    up = base_in_world[:3, 2]
    horizontal = toward_world - up * (toward_world @ up)
    if np.linalg.norm(horizontal) < 1e-6:
        horizontal = base_in_world[:3, 0]
    horizontal = unit(horizontal)
    side = np.cross(up, horizontal)
    az, el = np.radians(CAMERA_AZIMUTH_DEG), np.radians(CAMERA_ELEVATION_DEG)
    direction = np.cos(el) * (np.cos(az) * horizontal + np.sin(az) * side) + np.sin(el) * up
    distance = 0.9 * radius / np.sin(np.radians(CAMERA_FOV_DEG) / 2.0)
    return center, distance * direction


def scene_direction(
    base_in_world: np.ndarray,
    targets_world: np.ndarray | None,
    frame_origins_world: list[np.ndarray],
) -> np.ndarray:
    """The direction the scene lies in from the base, (3,), world: toward the targets' mean.

    Without targets, toward the frames' mean origin; without frames, the base's x axis.
    """
    if targets_world is not None:
        return targets_world.mean(axis=0) - base_in_world[:3, 3]
    if frame_origins_world:
        return np.mean(frame_origins_world, axis=0) - base_in_world[:3, 3]
    return base_in_world[:3, 0]
