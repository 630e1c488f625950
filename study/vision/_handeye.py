"""Hand-eye calibration by homography: the grid, the fit of ``H``, the fit's report.

``H`` is fitted between where the robot believes its tool is and where the camera sees
it, so ``H`` absorbs part of the robot's kinematic error (see ``docs/vision.md``).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from study.errors import VisionError

from ._camera import DEFAULT_SIGMA_PX, PinholeCamera, observe
from ._homography import Array, Homography, _points, estimate_homography

PointMap = Callable[[Array], Array]
"""A map of (K, 3) points of {O}, m, to (K, 3) points of {O}, m."""


def hand_eye_grid(center_xy_m: tuple[float, float], size_m: float, k: int = 5) -> Array:
    """A k x k square grid of plane points, side ``size_m``, centred on ``center_xy_m``.

    Returns:
        Shape (k * k, 2), m; x varies fastest.
    """
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 2:
        raise VisionError(f"hand_eye_grid: k must be an integer >= 2, found {k!r}")
    if not (math.isfinite(size_m) and size_m > 0):
        raise VisionError(f"hand_eye_grid: size_m must be positive, found {size_m!r}")
    offsets = np.linspace(-size_m / 2, size_m / 2, int(k))
    y, x = np.meshgrid(center_xy_m[1] + offsets, center_xy_m[0] + offsets, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel()])


def _mapped(function: PointMap, points: Array, name: str) -> Array:
    """Call a user point map and check that it gives (K, 3) finite points back."""
    out = np.asarray(function(points.copy()), dtype=float)
    if out.shape != points.shape:
        raise VisionError(
            f"{name} returned shape {out.shape} for {points.shape} points; expected {points.shape}"
        )
    bad = np.flatnonzero(~np.all(np.isfinite(out), axis=1))
    if bad.size:
        raise VisionError(
            f"{name} returned a non-finite point at row {bad[0]}: {out[bad[0]].tolist()}"
        )
    return out


def calibrate_hand_eye(
    camera: PinholeCamera,
    believed_to_actual: PointMap,
    grid_xy_m: Array,
    plane_z_m: float,
    rng: np.random.Generator,
    sigma_px: float = DEFAULT_SIGMA_PX,
) -> Homography:
    """Fit ``H`` between where the robot believes its tool is and where the camera sees it.

    The robot places its tool at each grid point of the plane *according to its model*;
    ``believed_to_actual`` says where the tool really is. The camera observes the actual
    points (with noise) and ``H`` is fitted between the *believed* plane xy and the pixels.

    Args:
        camera: the exact camera.
        believed_to_actual: (K, 3) commanded points of {O}, m -> (K, 3) reached points, m
            (for instance IK on the robot's model, then FK on the true robot).
        grid_xy_m: shape (K, 2), the plane points to place the tool at, m.
        plane_z_m: height of the plane in {O}, m.
        rng: seeded generator of the pixel noise.
        sigma_px: pixel noise, px per coordinate.

    Returns:
        The fitted :class:`Homography` (with ``plane_z_m`` set).
    """
    grid = _points(grid_xy_m, 2, "grid_xy_m")
    believed_in_base = np.column_stack([grid, np.full(len(grid), float(plane_z_m))])
    actual_in_base = _mapped(believed_to_actual, believed_in_base, "believed_to_actual")
    pixels = observe(camera, actual_in_base, rng, sigma_px)
    return estimate_homography(grid, pixels, plane_z_m=float(plane_z_m))


def homography_report(
    homography: Homography, camera: PinholeCamera, plane_xy_m: Array, plane_z_m: float
) -> dict[str, float]:
    """Quality of ``H``: its reprojection RMS and its back-projection error on the plane.

    The back-projection error compares ``H^-1`` of the exact (noise-free) projections of
    known plane points with the points themselves. For an ``H`` fitted to the positions
    a nominal model believes in, it is the part of the kinematic error that ``H`` absorbs
    (plus the effect of the pixel noise on the fit).

    Args:
        homography: the fitted homography.
        camera: the exact camera.
        plane_xy_m: shape (K, 2), plane points to check, m.
        plane_z_m: height of the plane in {O}, m.

    Returns:
        ``reprojection_rms_px``, ``reprojection_max_px``, ``n_points`` (of the fit),
        ``back_projection_rms_mm``, ``back_projection_max_mm``, ``n_checked``.
    """
    plane = _points(plane_xy_m, 2, "plane_xy_m")
    exact_pixels = camera.project(np.column_stack([plane, np.full(len(plane), plane_z_m)]))
    error_m = np.linalg.norm(homography.to_plane(exact_pixels) - plane, axis=1)
    return {
        **homography.quality(),
        "back_projection_rms_mm": float(np.sqrt(np.mean(error_m**2)) * 1e3),
        "back_projection_max_mm": float(np.max(error_m) * 1e3),
        "n_checked": len(plane),
    }
