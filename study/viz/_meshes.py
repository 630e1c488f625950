"""Shaded triangle meshes for meshcat: crease normals, spheres, tubes, arrows, materials.

meshcat draws a mesh file's facet normals as given; the UR5's collision ``.stl`` files
have all-zero normals (drawn black). :func:`crease_normals` recomputes them from the
vertex order, smooth up to a crease angle; :class:`ShadedMesh` sends triangles with
those per-vertex normals. Every builder here returns ``(positions, normals, faces)``:
shapes (V, 3) m, (V, 3) unit vectors, (F, 3) vertex indices.
"""

from __future__ import annotations

import warnings

import numpy as np

with warnings.catch_warnings():  # meshcat's server imports zmq.eventloop.ioloop, deprecated
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat.geometry as mg

CREASE_DEG = 35.0


class ShadedMesh(mg.Geometry):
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
        """The three.js JSON of the geometry (meshcat's serialisation)."""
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


def unit(vectors: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    """Vectors (..., 3) scaled to length 1; a zero vector stays zero, or becomes ``fallback``."""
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
    face_normals = unit(area_normals, np.array([0.0, 0.0, 1.0]))
    vertex_sum = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(vertex_sum, faces[:, k], area_normals)
    vertex_normals = unit(vertex_sum)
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


def sphere(radius: float, rings: int = 8, segments: int = 14):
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


def merge(parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]]):
    """One mesh of several ``(positions, normals, faces)``, faces re-indexed."""
    positions, normals, faces, offset = [], [], [], 0
    for pos, nrm, fac in parts:
        positions.append(pos)
        normals.append(nrm)
        faces.append(fac + offset)
        offset += len(pos)
    return np.concatenate(positions), np.concatenate(normals), np.concatenate(faces)


def spheres(centers: np.ndarray, radius: float):
    """A sphere of ``radius`` (m) at each of ``centers`` (K, 3), as one mesh."""
    pos, nrm, fac = sphere(radius)
    return merge([(pos + c, nrm, fac) for c in centers])


def ellipsoids(centers: np.ndarray, radii: np.ndarray, axes: np.ndarray):
    """An ellipsoid at each of ``centers`` (K, 3), as one mesh.

    Args:
        centers: shape (K, 3), m.
        radii: shape (K, 3), the semi-axes, m (a zero one gives a flat disc).
        axes: shape (K, 3, 3), columns the unit directions of the semi-axes.
    """
    pos, nrm, fac = sphere(1.0)
    parts = []
    for center, r, frame in zip(centers, radii, axes, strict=True):
        stretch = frame * r  # columns scaled: x -> frame @ diag(r) @ x
        inverse = frame / np.where(r > 0, r, 1e-12)  # normals: frame @ diag(1/r) @ n
        parts.append((pos @ stretch.T + center, unit(nrm @ inverse.T), fac))
    return merge(parts)


def tube(start: np.ndarray, end: np.ndarray, radius: float, segments: int = 10):
    """An open cylinder from ``start`` to ``end``: ``(positions, normals, faces)``."""
    axis = end - start
    helper = (
        np.array([1.0, 0.0, 0.0])
        if abs(axis[0]) < 0.9 * np.linalg.norm(axis)
        else np.array([0.0, 1.0, 0.0])
    )
    u = unit(np.cross(axis, helper))
    w = unit(np.cross(axis, u))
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


def arrows(starts: np.ndarray, ends: np.ndarray, radius: float):
    """A tube from each start to its end (shapes (K, 3), m), ending in a ball, as one mesh."""
    parts = []
    for start, end in zip(starts, ends, strict=True):
        if np.linalg.norm(end - start) > 1e-9:
            parts.append(tube(start, end, radius))
        pos, nrm, fac = sphere(1.8 * radius, rings=6, segments=10)
        parts.append((pos + end, nrm, fac))
    return merge(parts)


def phong(color: int, opacity: float = 1.0, **extra) -> mg.MeshPhongMaterial:
    """A shiny material of colour 0xRRGGBB; ``extra`` are three.js material properties."""
    return mg.MeshPhongMaterial(color=int(color), opacity=float(opacity), shininess=40, **extra)


def overlay(color: int, opacity: float = 1.0) -> mg.MeshPhongMaterial:
    """A material drawn over the robot (no depth test): frames and targets sit in the flange."""
    return phong(color, opacity, transparent=True, depthTest=False, depthWrite=False)
