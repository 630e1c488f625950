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
  in the legend ("errors x100").
  Frames, targets and errors are drawn over the robot (no depth test): they sit in
  or under the tool flange.
* ``points``: an optional point cloud.

Positions are given in the robot's base frame (``robot.base_frame``, m) and drawn in
the Pinocchio world frame of the URDF: ``p_world = robot.base_in_world @ p_base``.
The camera looks at the centre of the scene (meshes, frames, targets, error tips,
points) from 50 degrees beside the targets' direction and 20 degrees above, from far
enough to see all of it; drag to orbit, right-drag to pan, wheel to zoom.

Meshes are taken only from files that :func:`study.urdf.check_urdf` approved (mesh
extension, inside the URDF's package folders): any other is refused with
:class:`~study.errors.RobotError` before anything is written. The page is written
atomically (a temporary file in the same folder, then :func:`os.replace`) and is
deterministic: meshcat's random object ids are replaced by ids numbered in drawing
order, so the same inputs give the same bytes.

:func:`screenshot` renders a page to PNG with Debian's ``chromium`` (headless, WebGL
on SwiftShader, host names unresolvable); :func:`demo_scene` gives the inputs of the
scene in ``docs/images/scene.png`` (made by ``python docs/make_screenshots.py``).

Example:
    >>> import tempfile
    >>> from pathlib import Path
    >>> from study import load_robot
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

import html as html_lib
import os
import re
import shutil
import subprocess
import tempfile
import types
import uuid
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import umsgpack

with warnings.catch_warnings():  # meshcat's server imports zmq.eventloop.ioloop, deprecated
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    from meshcat.servers.tree import SceneTree
    from meshcat.servers.zmqserver import ZMQWebSocketBridge
    from pinocchio.visualize import MeshcatVisualizer

from study.errors import OutputError, RobotError
from study.kinematics import check_urdf

__all__ = [
    "CHROMIUM_FLAGS",
    "SceneFrame",
    "SceneRobot",
    "crease_normals",
    "demo_scene",
    "external_urls",
    "find_chromium",
    "screenshot",
    "write_scene",
]

POSTURE_COLORS = (0xC5CCD6, 0xF0A04B, 0x7FB3D5, 0x9CCC65, 0xBA68C8, 0x4DB6AC)
POSTURE_OPACITY = (1.0, 0.6)  # first posture opaque, the others slightly transparent
AXIS_COLORS = (0xE53935, 0x43A047, 0x1E88E5)  # x, y, z
TARGET_COLOR = 0xFFC107
ERROR_COLOR = 0xFF1493
POINT_COLOR = (0.9, 0.9, 0.9)
CREASE_DEG = 35.0
HALO_M = 0.03  # frames whose origins are closer than this are drawn as concentric halos
GRID_CELL_M = 0.1  # meshcat's grid (20 m, 40 cells) is scaled to cells of this size
CAMERA_FOV_DEG = 75.0  # meshcat's default perspective camera
CAMERA_ELEVATION_DEG = 20.0
CAMERA_AZIMUTH_DEG = 50.0  # from the mean direction of the targets, about the base z axis

CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--host-resolver-rules=MAP * ~NOTFOUND",
)

_URL_PATTERN = re.compile(
    r"""(?:\bsrc\s*=\s*["']?|\bhref\s*=\s*["']?|url\(\s*["']?|@import\s+["']?)\s*((?:https?:)?//[^"'\s)>]*)""",
    re.IGNORECASE,
)


@dataclass(frozen=True)
class SceneRobot:
    """One robot posture to draw.

    Attributes:
        label: shown in the legend and as the tree node ``robots/<label>``, e.g.
            ``"A (compensated)"``.
        q: joint angles, shape (6,), rad.
    """

    label: str
    q: np.ndarray


@dataclass(frozen=True)
class SceneFrame:
    """A tool frame to draw as a small RGB triad, node ``frames/<label>``.

    Attributes:
        label: ``"nominal"``, ``"calibrated"``, ``"true"``...
        pose_in_base: the frame in the robot's base frame, shape (4, 4), m.
        color: 0xRRGGBB of the sphere at the frame's origin (and of its legend entry).
    """

    label: str
    pose_in_base: np.ndarray
    color: int


NOMINAL_COLOR, CALIBRATED_COLOR, TRUE_COLOR = 0xF0F0F0, 0x30C0E0, 0xE05020


def compensated_posture(robot, calibrated_model, name: str, q: np.ndarray):
    """The robot at target ``name`` with its compensated joint angles q (6,), rad, and the
    tool frames the nominal and the calibrated Pinocchio models put there.

    Returns:
        ``(SceneRobot, [SceneFrame nominal, SceneFrame calibrated])``.
    """
    return SceneRobot(f"{name} (compensated)", q), [
        SceneFrame(f"{name} nominal", robot.tool_pose(q), NOMINAL_COLOR),
        SceneFrame(
            f"{name} calibrated", robot.tool_pose(q, model=calibrated_model), CALIBRATED_COLOR
        ),
    ]


# --- meshcat without a server ------------------------------------------------------------
class _Reply:
    def __init__(self) -> None:
        self.messages: list[bytes] = []

    def send(self, message: bytes) -> None:
        self.messages.append(message)


class _StaticWindow:
    """A meshcat window that keeps the scene in this process: no server, no socket.

    Each command is handed to meshcat's own server code
    (:meth:`ZMQWebSocketBridge.handle_zmq`, on a stand-in bridge with just a scene
    tree), so :meth:`meshcat.Visualizer.static_html` gives the page meshcat's server
    would give. Object ids are renumbered in drawing order, for reproducible pages.
    """

    _UUID = re.compile(r"^[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}$")

    def __init__(self) -> None:
        self._bridge = types.SimpleNamespace(
            tree=SceneTree(),
            zmq_socket=_Reply(),
            websocket_pool=set(),
            forward_to_websockets=lambda frames: None,
        )
        self._ids: dict[str, str] = {}

    def _stable(self, value):
        if isinstance(value, dict):
            return {key: self._stable(item) for key, item in value.items()}
        if isinstance(value, list):
            return [self._stable(item) for item in value]
        if isinstance(value, str) and self._UUID.match(value):
            if value not in self._ids:
                self._ids[value] = str(uuid.UUID(int=len(self._ids) + 1))
            return self._ids[value]
        return value

    def _handle(self, frames: list[bytes]) -> bytes:
        ZMQWebSocketBridge.handle_zmq(self._bridge, frames)
        return self._bridge.zmq_socket.messages.pop()

    def send(self, command) -> None:
        data = self._stable(command.lower())
        frames = [data["type"].encode("utf-8"), data["path"].encode("utf-8"), umsgpack.packb(data)]
        reply = self._handle(frames)
        if reply != b"ok":
            raise RuntimeError(f"meshcat refused a {data['type']} command: {reply!r}")

    def get_scene(self) -> str:
        return self._handle([b"get_scene"]).decode("utf-8")


# --- geometry ----------------------------------------------------------------------------
class _ShadedMesh(mg.Geometry):
    """Triangles with per-vertex normals (a three.js BufferGeometry).

    Args:
        positions: shape (V, 3), m.
        normals: shape (V, 3), unit vectors.
        faces: shape (F, 3), indices into ``positions``.
    """

    def __init__(self, positions: np.ndarray, normals: np.ndarray, faces: np.ndarray):
        super().__init__()
        self.positions = np.ascontiguousarray(positions, dtype=np.float32)
        self.normals = np.ascontiguousarray(normals, dtype=np.float32)
        self.faces = np.ascontiguousarray(faces, dtype=np.uint32)

    def lower(self, object_data):
        return {
            "uuid": self.uuid,
            "type": "BufferGeometry",
            "data": {
                "attributes": {
                    "position": mg.pack_numpy_array(self.positions.T),
                    "normal": mg.pack_numpy_array(self.normals.T),
                },
                "index": mg.pack_numpy_array(self.faces.T),
            },
        }


def _unit(vectors: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    norms = np.linalg.norm(vectors, axis=-1, keepdims=True)
    safe = np.where(norms > 1e-12, norms, 1.0)
    out = vectors / safe
    if fallback is not None:
        out = np.where(norms > 1e-12, out, fallback)
    return out


def crease_normals(vertices: np.ndarray, faces: np.ndarray, crease_deg: float = CREASE_DEG):
    """Split a triangle mesh at sharp edges and give each corner a normal.

    A corner gets the area-weighted mean normal of the faces around its vertex when that
    mean is within ``crease_deg`` of its own face's normal (smooth surfaces), else its
    face's normal (flat facets at sharp edges). The facet normals stored in a mesh file
    are not used: they are recomputed from the vertex order (counter-clockwise = outside).

    Args:
        vertices: shape (V, 3).
        faces: shape (F, 3), vertex indices.
        crease_deg: the largest angle between a face and the mean normal of a vertex
            at which the vertex is still drawn smooth, degrees.

    Returns:
        ``(positions, normals, faces)``: shapes (W, 3), (W, 3), (F, 3).

    Example:
        >>> cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
        >>> quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6)]
        >>> quads += [(0, 2, 6, 4), (1, 5, 7, 3)]
        >>> tris = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
        >>> positions, normals, _ = crease_normals(cube, tris)
        >>> positions.shape  # 8 corners x 3 faces: every edge of a cube is sharp
        (24, 3)
        >>> len({tuple(n) for n in normals.round(6).tolist()})  # one per face, pointing out
        6
        >>> bool(np.all(np.einsum("ij,ij->i", normals, positions - 0.5) > 0))
        True
    """
    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=np.int64)
    if faces.size == 0:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    corners = vertices[faces]  # (F, 3, 3)
    area_normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    face_normals = _unit(area_normals, np.array([0.0, 0.0, 1.0]))
    vertex_sum = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(vertex_sum, faces[:, k], area_normals)
    vertex_normals = _unit(vertex_sum)
    corner_vertex = faces.reshape(-1)
    corner_face = np.repeat(np.arange(len(faces)), 3)
    cosine = np.einsum("ij,ij->i", vertex_normals[corner_vertex], face_normals[corner_face])
    smooth = cosine >= np.cos(np.radians(crease_deg))
    # Corners at one vertex share a normal if smooth, or if their faces are coplanar.
    flat_key = np.round(face_normals[corner_face] * 1e4).astype(np.int64)
    flat_key[smooth] = 2 * 10**4  # outside [-1e4, 1e4]: one key for the smooth corners
    key = np.column_stack([corner_vertex, flat_key])
    unique_keys, inverse = np.unique(key, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    first = np.zeros(len(unique_keys), dtype=np.int64)
    first[inverse[::-1]] = np.arange(len(key))[::-1]
    normals = np.where(
        smooth[first, None], vertex_normals[corner_vertex[first]], face_normals[corner_face[first]]
    )
    return vertices[unique_keys[:, 0]], normals, inverse.reshape(-1, 3)


def _sphere(radius: float, rings: int = 8, segments: int = 14):
    """A UV sphere about the origin: ``(positions, normals, faces)``."""
    theta = np.linspace(0.0, np.pi, rings + 1)
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    normals = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1).reshape(
        -1, 3
    )
    idx = np.arange((rings + 1) * (segments + 1)).reshape(rings + 1, segments + 1)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate([np.stack([a, c, d], 1), np.stack([a, d, b], 1)])
    return radius * normals, normals, faces


def _merge(parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]]):
    positions, normals, faces, offset = [], [], [], 0
    for pos, nrm, fac in parts:
        positions.append(pos)
        normals.append(nrm)
        faces.append(fac + offset)
        offset += len(pos)
    return np.concatenate(positions), np.concatenate(normals), np.concatenate(faces)


def _spheres(centers: np.ndarray, radius: float):
    pos, nrm, fac = _sphere(radius)
    return _merge([(pos + c, nrm, fac) for c in centers])


def _tube(start: np.ndarray, end: np.ndarray, radius: float, segments: int = 10):
    """An open cylinder from ``start`` to ``end``: ``(positions, normals, faces)``."""
    axis = end - start
    helper = (
        np.array([1.0, 0.0, 0.0])
        if abs(axis[0]) < 0.9 * np.linalg.norm(axis)
        else np.array([0.0, 1.0, 0.0])
    )
    u = _unit(np.cross(axis, helper))
    w = _unit(np.cross(axis, u))
    angle = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    ring = np.cos(angle)[:, None] * u + np.sin(angle)[:, None] * w  # (S, 3)
    positions = np.concatenate([start + radius * ring, end + radius * ring])
    normals = np.concatenate([ring, ring])
    i = np.arange(segments)
    j = (i + 1) % segments
    faces = np.concatenate(
        [np.stack([i, j, j + segments], 1), np.stack([i, j + segments, i + segments], 1)]
    )
    return positions, normals, faces


def _arrows(starts: np.ndarray, ends: np.ndarray, radius: float):
    parts = []
    for start, end in zip(starts, ends, strict=True):
        if np.linalg.norm(end - start) > 1e-9:
            parts.append(_tube(start, end, radius))
        pos, nrm, fac = _sphere(1.8 * radius, rings=6, segments=10)
        parts.append((pos + end, nrm, fac))
    return _merge(parts)


def _phong(color: int, opacity: float = 1.0, **extra) -> mg.MeshPhongMaterial:
    return mg.MeshPhongMaterial(color=int(color), opacity=float(opacity), shininess=40, **extra)


def _overlay(color: int, opacity: float = 1.0) -> mg.MeshPhongMaterial:
    """A material drawn over the robot (no depth test): frames and targets sit in the flange."""
    return _phong(color, opacity, transparent=True, depthTest=False, depthWrite=False)


# --- the robot -----------------------------------------------------------------------------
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
        return _ShadedMesh(*crease_normals(vertices, faces))


def _geometry_model(robot) -> tuple[pin.GeometryModel, set[Path]]:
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


def _draw_robot(
    vis, robot, geometry, approved, posture: SceneRobot, node: str, color: int, opacity: float
):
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


# --- inputs ------------------------------------------------------------------------------------
def _points(name: str, value, n: int | None = None) -> np.ndarray | None:
    if value is None:
        return None
    array = np.asarray(value, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3 or (n is not None and len(array) != n):
        want = f"({n}, 3)" if n is not None else "(K, 3)"
        raise ValueError(f"{name}: expected shape {want}, found {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    return array


def _node_names(labels: list[str]) -> list[str]:
    names: list[str] = []
    for label in labels:
        base = re.sub(r"[/\x00-\x1f]+", "_", label).strip() or "unnamed"
        name, k = base, 2
        while name in names:
            name, k = f"{base} ({k})", k + 1
        names.append(name)
    return names


def _to_world(base_in_world: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ base_in_world[:3, :3].T + base_in_world[:3, 3]


# --- the page ----------------------------------------------------------------------------------
def _css(color: int) -> str:
    return f"#{int(color) & 0xFFFFFF:06x}"


_LEGEND_STYLE = (
    "#study-legend{position:absolute;left:10px;top:10px;z-index:10;max-width:40vw;"
    "background:rgba(255,255,255,0.86);color:#222;border-radius:6px;padding:8px 11px;"
    "font:13px/1.45 sans-serif;box-shadow:0 1px 4px rgba(0,0,0,0.35);pointer-events:none}"
    "#study-legend .t{font-weight:bold;font-size:14px;margin-bottom:3px}"
    "#study-legend .h{color:#555;margin-top:4px}"
    "#study-legend .f{color:#666;font-size:11px;margin-top:5px}"
    "#study-legend .sw{display:inline-block;width:22px;height:11px;margin-right:6px;"
    "border:1px solid #777;vertical-align:-1px}"
    "#study-legend .dot{display:inline-block;width:10px;height:10px;border-radius:50%;"
    "margin:0 8px 0 6px;border:1px solid #555;vertical-align:-1px}"
    "#study-legend .dot.small{width:6px;height:6px;background:#ddd}"
    "#study-legend .bar{display:inline-block;width:22px;height:4px;margin-right:6px;"
    "vertical-align:3px}"
    "#study-legend b{font-weight:bold}"
)


def _swatch(kind: str, color: int, text: str, opacity: float = 1.0) -> str:
    style = f"background:{_css(color)}" + (f";opacity:{opacity:g}" if opacity != 1.0 else "")
    return f'<div><span class="{kind}" style="{style}"></span>{text}</div>'


def _legend(title, postures, posture_colors, frames, n_targets, errors_m, magnify, n_points):
    """The legend: a ``<style>`` and a ``<div id="study-legend">``, labels HTML-escaped."""
    e = html_lib.escape
    rows = [f'<div class="t">{e(title)}</div>'] if title else []
    if postures:
        rows.append('<div class="h">robot postures</div>')
        for posture, (color, opacity) in zip(postures, posture_colors, strict=True):
            rows.append(_swatch("sw", color, e(posture.label), opacity))
    if frames:
        axes = " ".join(
            f'<b style="color:{_css(c)}">{a}</b>' for a, c in zip("xyz", AXIS_COLORS, strict=True)
        )
        rows.append(f'<div class="h">tool frames {axes}</div>')
        rows += [_swatch("dot", frame.color, e(frame.label)) for frame in frames]
    if n_targets:
        rows.append('<div class="h">targets</div>')
        rows.append(_swatch("dot", TARGET_COLOR, f"{n_targets} targets"))
    if errors_m is not None and len(errors_m):
        mm = errors_m * 1e3
        text = f"errors &times;{magnify:g} (max {mm.max():.2f} mm, mean {mm.mean():.2f} mm)"
        rows.append(_swatch("bar", ERROR_COLOR, text))
    if n_points:
        rows.append(f'<div><span class="dot small"></span>{n_points} points</div>')
    hints = "drag: orbit &middot; right-drag: pan &middot; wheel: zoom"
    rows.append(f'<div class="f">grid {GRID_CELL_M:g} m &middot; {hints}</div>')
    return f'<style>{_LEGEND_STYLE}</style>\n<div id="study-legend">{"".join(rows)}</div>\n'


def external_urls(page: str) -> list[str]:
    """The absolute URLs a page would load: ``src=``, ``href=``, ``url(...)``, ``@import``.

    Args:
        page: HTML text.

    Returns:
        The URLs found (``http://``, ``https://`` or scheme-relative ``//``), in order.

    Example:
        >>> external_urls('<img src="https://x.org/a.png"><a href=#top>top</a>')
        ['https://x.org/a.png']
    """
    return _URL_PATTERN.findall(page)


def _camera(vis, center_world: np.ndarray, offset_world: np.ndarray) -> str:
    """Point meshcat's default camera from ``center + offset`` at ``center`` (world, m).

    meshcat draws its z-up world in a y-up three.js scene turned by Rx(-90 deg), and
    hangs the camera ``/Cameras/default/rotated/<object>`` under Rx(+90 deg): the
    camera's own coordinates are the three.js ones, ``(x, z, -y)`` of the world. Its
    position is a meshcat property; the point its orbit controls look at and turn about
    is not (meshcat 0.3 has no command for it) and is set by the one line of JavaScript
    returned here.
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


def _frame_camera(points_world: np.ndarray, toward_world: np.ndarray, base_in_world: np.ndarray):
    low, high = points_world.min(axis=0), points_world.max(axis=0)
    center = 0.5 * (low + high)
    radius = max(float(np.max(np.linalg.norm(points_world - center, axis=1))) + 0.02, 0.3)
    up = base_in_world[:3, 2]
    horizontal = toward_world - up * (toward_world @ up)
    if np.linalg.norm(horizontal) < 1e-6:
        horizontal = base_in_world[:3, 0]
    horizontal = _unit(horizontal)
    side = np.cross(up, horizontal)
    az, el = np.radians(CAMERA_AZIMUTH_DEG), np.radians(CAMERA_ELEVATION_DEG)
    direction = np.cos(el) * (np.cos(az) * horizontal + np.sin(az) * side) + np.sin(el) * up
    distance = 0.9 * radius / np.sin(np.radians(CAMERA_FOV_DEG) / 2.0)
    return center, distance * direction


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to a temporary file next to ``path``, then rename it."""
    folder = path.parent
    if not folder.is_dir():
        raise OutputError(f"{path}: cannot write the scene: folder {folder} does not exist")
    if path.is_dir():
        raise OutputError(f"{path}: cannot write the scene: it is a folder")
    mode = path.stat().st_mode & 0o777 if path.exists() else 0o644
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as error:
        raise OutputError(f"{path}: cannot write the scene: {error.strerror}") from None
    temporary = Path(name)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(text.encode("utf-8"))
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(temporary, mode)
        os.replace(temporary, path)
    except OSError as error:
        temporary.unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write the scene: {error.strerror}") from None
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


def write_scene(
    path: str | os.PathLike,
    robot,
    postures: Sequence[SceneRobot],
    frames: Sequence[SceneFrame] = (),
    targets_m: np.ndarray | None = None,
    reached_m: np.ndarray | None = None,
    magnify: float = 100.0,
    points_m: np.ndarray | None = None,
    point_colors: np.ndarray | None = None,
    title: str = "",
) -> Path:
    """Write a self-contained HTML page showing the robot, tool frames, targets and errors.

    Args:
        path: the ``.html`` file to write (replaced atomically if it exists); its folder
            must exist.
        robot: a :class:`study.robot.Robot`; its URDF's collision meshes are drawn.
        postures: the robot postures to draw, each its own tree node ``robots/<label>``;
            the first opaque, the others slightly transparent.
        frames: tool frames to draw as RGB triads, nodes ``frames/<label>``.
        targets_m: target positions in the base frame, shape (K, 3), m.
        reached_m: the positions reached for each target, base frame, shape (K, 3), m;
            needs ``targets_m``. Each error is drawn from the target to
            ``target + magnify * (reached - target)``.
        magnify: the factor applied to the errors (stated in the legend), > 0.
        points_m: an optional point cloud in the base frame, shape (N, 3), m.
        point_colors: RGB in [0, 1] of each point, shape (N, 3) (default light grey).
        title: a line at the top of the legend and the page's title.

    Returns:
        ``path``, as a :class:`~pathlib.Path`.

    Raises:
        RobotError: the URDF names a mesh that :func:`study.urdf.check_urdf` refuses, or
            a mesh cannot be drawn.
        OutputError: the page cannot be written.
        ValueError: an argument has the wrong shape or a non-finite value.
    """
    path = Path(path)
    postures, frames = list(postures), list(frames)
    for posture in postures:
        q = np.asarray(posture.q, dtype=float)
        if q.shape != (robot.model.nq,) or not np.all(np.isfinite(q)):
            raise ValueError(
                f"posture {posture.label!r}: q must be {robot.model.nq} finite angles, found {q!r}"
            )
    for frame in frames:
        pose = np.asarray(frame.pose_in_base, dtype=float)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise ValueError(f"frame {frame.label!r}: pose_in_base must be a finite (4, 4) matrix")
    targets = _points("targets_m", targets_m)
    reached = _points("reached_m", reached_m, None if targets is None else len(targets))
    if reached is not None and targets is None:
        raise ValueError("reached_m needs targets_m")
    if not (np.isfinite(magnify) and magnify > 0):
        raise ValueError(f"magnify must be a positive number, found {magnify!r}")
    points = _points("points_m", points_m)
    colors = None
    if point_colors is not None:
        if points is None:
            raise ValueError("point_colors needs points_m")
        colors = _points("point_colors", point_colors, len(points))
        if np.any(colors < 0) or np.any(colors > 1):
            raise ValueError("point_colors must be RGB values in [0, 1]")

    base_in_world = np.asarray(robot.base_in_world, dtype=float)
    geometry, approved = _geometry_model(robot) if postures else (None, set())
    vis = meshcat.Visualizer(window=_StaticWindow())
    grid = np.diag([GRID_CELL_M / 0.5] * 3 + [1.0])
    grid[:3, :3] = base_in_world[:3, :3] @ grid[:3, :3]
    grid[:3, 3] = base_in_world[:3, 3]
    vis["/Grid"].set_transform(grid)
    vis["/Axes"].set_property("visible", False)  # the world's axes: the base frame is turned
    extent: list[np.ndarray] = [base_in_world[:3, 3]]

    posture_colors = [
        (POSTURE_COLORS[i % len(POSTURE_COLORS)], POSTURE_OPACITY[min(i, len(POSTURE_OPACITY) - 1)])
        for i in range(len(postures))
    ]
    for posture, name, (color, opacity) in zip(
        postures, _node_names([p.label for p in postures]), posture_colors, strict=True
    ):
        extent += _draw_robot(
            vis, robot, geometry, approved, posture, f"robots/{name}", color, opacity
        )

    axis_m, axis_radius_m = 0.1, 0.004
    cylinder_to_axis = [  # meshcat cylinders lie along y: turn them onto x, y, z
        np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
        np.eye(3),
        np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    ]
    frame_origins: list[np.ndarray] = []
    for frame, name in zip(frames, _node_names([f.label for f in frames]), strict=True):
        node = vis[f"frames/{name}"]
        frame_in_world = base_in_world @ np.asarray(frame.pose_in_base, dtype=float)
        node.set_transform(frame_in_world)
        frame_origins.append(frame_in_world[:3, 3])
        for k, axis in enumerate("xyz"):
            placement = np.eye(4)
            placement[:3, :3] = cylinder_to_axis[k]
            placement[:3, 3] = np.eye(3)[k] * axis_m / 2.0
            node[axis].set_object(mg.Cylinder(axis_m, axis_radius_m), _overlay(AXIS_COLORS[k]))
            node[axis].set_transform(placement)
        # rank: how many earlier frames share this origin (within HALO_M): halo number
        rank = sum(np.linalg.norm(o - frame_in_world[:3, 3]) < HALO_M for o in frame_origins[:-1])
        radius, opacity = 0.008 + 0.005 * rank, (1.0 if rank == 0 else max(0.5 - 0.1 * rank, 0.2))
        node["origin"].set_object(mg.Sphere(radius), _overlay(frame.color, opacity))

    extent += frame_origins
    errors_m = None
    if targets is not None:
        targets_world = _to_world(base_in_world, targets)
        vis["targets"].set_object(
            _ShadedMesh(*_spheres(targets_world, 0.009)), _overlay(TARGET_COLOR)
        )
        extent += list(targets_world)
        if reached is not None:
            errors_m = np.linalg.norm(reached - targets, axis=1)
            tips_world = _to_world(base_in_world, targets + magnify * (reached - targets))
            vis["errors"].set_object(
                _ShadedMesh(*_arrows(targets_world, tips_world, 0.0035)), _overlay(ERROR_COLOR)
            )
            extent += list(tips_world)
    if points is not None and len(points):
        points_world = _to_world(base_in_world, points)
        rgb = np.tile(POINT_COLOR, (len(points), 1)) if colors is None else colors
        cloud = mg.PointsGeometry(points_world.T.astype(np.float32), color=rgb.T.astype(np.float32))
        vis["points"].set_object(cloud, mg.PointsMaterial(size=0.006))
        extent += list(points_world)

    if targets is not None:
        toward = _to_world(base_in_world, targets).mean(axis=0) - base_in_world[:3, 3]
    elif frames:
        toward = np.mean(frame_origins, axis=0) - base_in_world[:3, 3]
    else:
        toward = base_in_world[:3, 0]
    center, offset = _frame_camera(np.array(extent), toward, base_in_world)
    camera_script = _camera(vis, center, offset)

    page = vis.static_html()
    legend = _legend(
        title,
        postures,
        posture_colors,
        frames,
        0 if targets is None else len(targets),
        errors_m,
        magnify,
        0 if points is None else len(points),
    )
    page = page.replace(
        "<title>MeshCat</title>", f"<title>{html_lib.escape(title or 'robot scene')}</title>", 1
    )
    page = page.replace("</body>", legend + camera_script + "</body>", 1)
    _write_atomic(path, page)
    return path


# --- rendering to PNG --------------------------------------------------------------------------
def find_chromium() -> str | None:
    """The path of Debian's ``chromium`` (or ``chromium-browser``), or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def screenshot(
    page: str | os.PathLike,
    png: str | os.PathLike,
    *,
    size: tuple[int, int] = (1024, 768),
    budget_ms: int = 8000,
    net_log: str | os.PathLike | None = None,
    chromium: str | None = None,
    timeout_s: float = 120.0,
) -> Path:
    """Render an HTML page to PNG with headless chromium (WebGL on SwiftShader).

    Chromium runs with :data:`CHROMIUM_FLAGS` (no sandbox, no GPU, no background
    networking, every host name unresolvable) and a fresh, temporary profile.

    Args:
        page: the ``.html`` file.
        png: the PNG to write.
        size: window width and height, pixels.
        budget_ms: virtual time the page gets before the capture, ms.
        net_log: if given, chromium writes its network log (JSON) there.
        chromium: the browser executable (default: :func:`find_chromium`).
        timeout_s: wall-clock limit, s.

    Returns:
        ``png``, as a :class:`~pathlib.Path`.

    Raises:
        OutputError: no chromium, or it wrote no PNG.
    """
    browser = chromium or find_chromium()
    if browser is None:
        raise OutputError(
            "chromium not found: install Debian's chromium (apt-get install chromium)"
        )
    page, png = Path(page).resolve(), Path(png).resolve()
    with tempfile.TemporaryDirectory(prefix="study-chromium-") as profile:
        command = [
            browser,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={size[0]},{size[1]}",
            f"--virtual-time-budget={int(budget_ms)}",
            f"--screenshot={png}",
        ]
        if net_log is not None:
            command.append(f"--log-net-log={Path(net_log).resolve()}")
        command.append(page.as_uri())
        png.unlink(missing_ok=True)
        try:
            result = subprocess.run(
                command, capture_output=True, text=True, timeout=timeout_s, check=False
            )
        except subprocess.TimeoutExpired:
            raise OutputError(f"{png}: chromium did not finish within {timeout_s:g} s") from None
        except OSError as error:
            raise OutputError(f"{png}: cannot run {browser}: {error.strerror}") from None
    if not png.is_file():
        tail = " ".join(result.stderr.strip().splitlines()[-3:])
        raise OutputError(
            f"{png}: chromium wrote no screenshot (exit status {result.returncode}): {tail}"
        )
    return png


# --- the scene of the documentation ----------------------------------------------------------
DEMO_Q_A = np.array([0.2134, -1.8881, -2.0418, -0.7826, 1.5708, -1.3574])
DEMO_Q_B = np.array([0.7547, -1.8637, -2.0774, -0.7713, 1.5708, -0.8161])
DEMO_TARGETS_M = np.array([[0.5155, 0.0, 0.1325], [0.4323, 0.2567, 0.1325]])


def demo_scene(robot) -> dict:
    """Inputs of :func:`write_scene` for the documentation's picture.

    Two postures with the tool pointing down at the two targets (0.5155, 0, 0.1325) and
    (0.4323, 0.2567, 0.1325) m (base frame), three tool frames at posture A (a made-up
    true tool 2.5 mm and 0.8 degrees off the nominal one, and a calibration 0.1 mm off
    the true one), errors of 0.1 mm and 3 mm.

    Args:
        robot: the UR5 (``load_robot("ur5")``).

    Returns:
        Keyword arguments of :func:`write_scene` (all but ``path`` and ``robot``).
    """
    nominal = robot.tool_pose(DEMO_Q_A)
    true = nominal.copy()
    true[:3, :3] = nominal[:3, :3] @ pin.exp3(np.radians([0.6, -0.4, 0.3]))
    true[:3, 3] += [0.0015, -0.0015, 0.0013]
    calibrated = true.copy()
    calibrated[:3, 3] += [0.0001, 0.0, 0.0]
    directions = np.array([[1.0, 0.0, 0.0], [-0.2, 0.8, 0.6]])
    errors = np.array([0.0001, 0.003])[:, None] * _unit(directions)
    return {
        "postures": [SceneRobot("A (compensated)", DEMO_Q_A), SceneRobot("B", DEMO_Q_B)],
        "frames": [
            SceneFrame("nominal", nominal, 0xFFFFFF),
            SceneFrame("calibrated", calibrated, 0x00BCD4),
            SceneFrame("true", true, 0xFF6D00),
        ],
        "targets_m": DEMO_TARGETS_M.copy(),
        "reached_m": DEMO_TARGETS_M + errors,
        "magnify": 100.0,
        "title": "UR5: targets and position errors",
    }
