"""The plane-to-image homography: the projective map, its fit and the fit's quality.

The fit is a Hartley-normalised DLT, then least squares on the reprojection error. A
homography ``H`` maps a plane point ``(x, y)`` (m, in {O}) to a pixel ``(u, v)`` (px,
in {I}); its inverse maps pixels back onto the plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from study.errors import VisionError

COLLINEARITY_TOL = 1e-6
"""Smallest accepted ratio of a point cloud's width across its main line to its length along it."""
DEGENERACY_TOL = 1e-9
"""Smallest accepted ratio of the DLT system's 8th to 1st singular value (Hartley-normalised)."""
AT_INFINITY_TOL = 1e-12
"""Smallest accepted |w| of a homogeneous point before dividing by it (relative)."""

Array = np.ndarray


def _points(value: Array, columns: int, name: str) -> Array:
    """``value`` as a finite float array of shape (N, columns), or a VisionError naming it."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 1 and array.shape == (columns,):
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != columns:
        raise VisionError(f"{name}: expected shape (N, {columns}), found {array.shape}")
    bad = np.flatnonzero(~np.all(np.isfinite(array), axis=1))
    if bad.size:
        raise VisionError(f"{name}: row {bad[0]} is not finite: {array[bad[0]].tolist()}")
    return array


def _homogeneous_to_xy(points: Array, name: str) -> Array:
    """(N, 3) homogeneous points -> (N, 2), refusing points at infinity."""
    w = points[:, 2]
    scale = np.max(np.abs(points), axis=1)
    bad = np.flatnonzero(np.abs(w) <= AT_INFINITY_TOL * np.maximum(scale, 1e-300))
    if bad.size:
        raise VisionError(f"{name}: point {bad[0]} maps to infinity (w = {w[bad[0]]:.3g})")
    return points[:, :2] / w[:, None]


def _apply(matrix: Array, xy: Array, name: str) -> Array:
    """Apply a 3x3 projective map to (N, 2) points."""
    ones = np.ones((len(xy), 1))
    return _homogeneous_to_xy(np.hstack([xy, ones]) @ matrix.T, name)


@dataclass(frozen=True, eq=False)
class Homography:
    """A plane-to-image homography with the quality of its fit.

    Attributes:
        matrix: shape (3, 3), maps homogeneous plane (x, y, 1) (m) to image (u, v, 1)
            (px); normalised so that ``matrix[2, 2] = 1``.
        rms_px: root mean square of the reprojection residuals over all 2K image
            coordinates, px (per coordinate, so that it estimates the pixel noise's sigma
            up to the factor ``sqrt((2K - 8) / 2K)``).
        max_px: largest reprojection error of one point (Euclidean), px.
        n_points: number of correspondences K of the fit (0 for an exact homography).
        plane_z_m: height of the plane in {O}, m, where known (the pick loop commands it).
        residuals_px: shape (K, 2), fitted minus measured pixels, px.
    """

    matrix: Array
    rms_px: float
    max_px: float
    n_points: int
    plane_z_m: float | None = None
    residuals_px: Array = field(default_factory=lambda: np.zeros((0, 2)), repr=False)

    def __post_init__(self) -> None:
        matrix = np.array(self.matrix, dtype=float)
        if matrix.shape != (3, 3) or not np.all(np.isfinite(matrix)):
            raise VisionError(
                f"homography: expected a finite (3, 3) matrix, found shape {matrix.shape}"
            )
        if abs(np.linalg.det(matrix)) <= AT_INFINITY_TOL * np.max(np.abs(matrix)) ** 3:
            raise VisionError("homography: the matrix is singular")
        matrix.setflags(write=False)
        object.__setattr__(self, "matrix", matrix)

    def to_image(self, plane_xy_m: Array) -> Array:
        """Pixels of plane points: (K, 2) m -> (K, 2) px."""
        return _apply(self.matrix, _points(plane_xy_m, 2, "plane_xy_m"), "plane_xy_m")

    def to_plane(self, pixels: Array) -> Array:
        """Plane points of pixels by ``H^-1``: (K, 2) px -> (K, 2) m."""
        return _apply(np.linalg.inv(self.matrix), _points(pixels, 2, "pixels"), "pixels")

    def quality(self) -> dict[str, float]:
        """The fit's figures: ``{"reprojection_rms_px", "reprojection_max_px", "n_points"}``."""
        return {
            "reprojection_rms_px": self.rms_px,
            "reprojection_max_px": self.max_px,
            "n_points": self.n_points,
        }


def _hartley(points: Array) -> Array:
    """Shape (3, 3): the similarity taking the centroid to 0 and the mean distance to sqrt(2)."""
    centroid = points.mean(axis=0)
    mean_distance = np.mean(np.linalg.norm(points - centroid, axis=1))
    scale = math.sqrt(2.0) / mean_distance
    return np.array(
        [[scale, 0.0, -scale * centroid[0]], [0.0, scale, -scale * centroid[1]], [0.0, 0.0, 1.0]]
    )


def _check_spread(points: Array, name: str) -> None:
    """Refuse a point cloud that is (near-)collinear or (near-)coincident."""
    centred = points - points.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False)
    if singular[0] == 0 or singular[1] / singular[0] < COLLINEARITY_TOL:
        ratio = 0.0 if singular[0] == 0 else singular[1] / singular[0]
        raise VisionError(
            f"{name}: the {len(points)} points are (near-)collinear (width across their line "
            f"{ratio:.2g} of their length, below {COLLINEARITY_TOL:g}); a homography needs points "
            f"spread over the plane, no three of four on one line"
        )


def _dlt(plane_n: Array, pixels_n: Array) -> Array:
    """Shape (3, 3): the DLT homography between normalised point sets (unit Frobenius norm)."""
    x, y = plane_n[:, 0], plane_n[:, 1]
    u, v = pixels_n[:, 0], pixels_n[:, 1]
    zeros, ones = np.zeros_like(x), np.ones_like(x)
    rows_u = np.column_stack([-x, -y, -ones, zeros, zeros, zeros, u * x, u * y, u])
    rows_v = np.column_stack([zeros, zeros, zeros, -x, -y, -ones, v * x, v * y, v])
    system = np.vstack([rows_u, rows_v])
    _, singular, vt = np.linalg.svd(system)
    if singular[7] / singular[0] < DEGENERACY_TOL:
        raise VisionError(
            f"the {len(x)} correspondences do not fix a homography (DLT rank below 8: "
            f"singular-value ratio {singular[7] / singular[0]:.2g}); "
            "are three of four points on one line?"
        )
    return vt[-1].reshape(3, 3)


def _refine(matrix_n: Array, plane_n: Array, pixels: Array, pixels_from_n: Array) -> Array:
    """Minimise the reprojection error (px) over the 8 free entries of the normalised H."""
    start = (matrix_n / matrix_n[2, 2]).ravel()[:8]

    def residuals(h: Array) -> Array:
        fitted = _apply(pixels_from_n @ np.append(h, 1.0).reshape(3, 3), plane_n, "plane_xy_m")
        return (fitted - pixels).ravel()

    solution = least_squares(residuals, start, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14)
    best = solution.x if solution.cost <= 0.5 * np.sum(residuals(start) ** 2) else start
    return np.append(best, 1.0).reshape(3, 3)


def estimate_homography(
    plane_xy_m: Array, pixels: Array, plane_z_m: float | None = None
) -> Homography:
    """The homography from plane points to pixels: Hartley-normalised DLT, then least squares.

    The refinement minimises the reprojection error in the image (px), the maximum
    likelihood fit when the pixels carry the noise and the plane points are exact.

    Args:
        plane_xy_m: shape (K, 2), plane points, m.
        pixels: shape (K, 2), their pixels, px.
        plane_z_m: the plane's height in {O}, m, kept with the result if given.

    Returns:
        The :class:`Homography`, ``matrix[2, 2] = 1``, with its reprojection RMS.

    Raises:
        VisionError: shapes differ, fewer than 4 correspondences, or the points are
            (near-)collinear or otherwise degenerate.
    """
    plane = _points(plane_xy_m, 2, "plane_xy_m")
    image = _points(pixels, 2, "pixels")
    if len(plane) != len(image):
        raise VisionError(
            f"plane_xy_m has {len(plane)} points but pixels has {len(image)}; they must pair up"
        )
    if len(plane) < 4:
        raise VisionError(f"a homography needs at least 4 correspondences, found {len(plane)}")
    _check_spread(plane, "plane_xy_m")
    _check_spread(image, "pixels")
    plane_to_n, pixels_to_n = _hartley(plane), _hartley(image)
    plane_n = _apply(plane_to_n, plane, "plane_xy_m")
    matrix_n = _dlt(plane_n, _apply(pixels_to_n, image, "pixels"))
    pixels_from_n = np.linalg.inv(pixels_to_n)
    matrix_n = _refine(matrix_n, plane_n, image, pixels_from_n)
    matrix = pixels_from_n @ matrix_n @ plane_to_n
    if abs(matrix[2, 2]) <= AT_INFINITY_TOL * np.max(np.abs(matrix)):
        raise VisionError(
            "the fitted homography maps the plane origin to infinity (H[2, 2] = 0); "
            "cannot normalise"
        )
    matrix = matrix / matrix[2, 2]
    residuals = _apply(matrix, plane, "plane_xy_m") - image
    return Homography(
        matrix,
        rms_px=float(np.sqrt(np.mean(residuals**2))),
        max_px=float(np.max(np.linalg.norm(residuals, axis=1))),
        n_points=len(plane),
        plane_z_m=plane_z_m,
        residuals_px=residuals,
    )
