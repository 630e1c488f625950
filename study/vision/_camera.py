"""The vision chain: a fixed pinhole camera, hand-eye calibration by homography, the pick loop.

Frames, as in the paper: base {O}, end effector {E}, target {T}, camera {V}, image {I}.
A camera fixed in the cell looks straight down at the conveyor plane ``z = plane_z_m``
(in {O}); a homography ``H`` maps a plane point ``(x, y)`` (m, in {O}) to a pixel
``(u, v)`` (px, in {I}). Hand-eye calibration fits ``H`` between where the robot
*believes* it put its tool and where the camera *sees* it, so ``H`` absorbs part of the
robot's kinematic error; the pick loop then sends the robot to ``H^-1`` of what the
camera sees. Lengths are in m, angles in rad, image coordinates in px; mm appear only in
names that say so (``error_mm``).

Example:
    >>> import numpy as np
    >>> from study.vision import PinholeCamera, estimate_homography, hand_eye_grid
    >>> camera = PinholeCamera.looking_down()
    >>> camera.project(np.array([[0.47, 0.13, 0.1325]]))
    array([[640., 512.]])
    >>> grid_xy_m = hand_eye_grid((0.47, 0.13), 0.3, k=5)
    >>> points_in_base = np.column_stack([grid_xy_m, np.full(len(grid_xy_m), 0.1325)])
    >>> homography = estimate_homography(grid_xy_m, camera.project(points_in_base))
    >>> homography.to_plane(np.array([[640.0, 512.0]])).round(6)
    array([[0.47, 0.13]])
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from study.errors import ConfigError, VisionError

CONVEYOR_Z_M = 0.1325
"""Height of the conveyor plane in {O}, m (points A and B of the paper lie on it)."""
DEFAULT_CENTER_XY_M = (0.47, 0.13)
"""Plane point under the default camera's optical axis, m: A and B are both in view."""
DEFAULT_SIGMA_PX = 0.1
ROTATION_TOL = 1e-9
"""Largest accepted deviation of ``camera_in_base``'s rotation from orthonormal."""
COLLINEARITY_TOL = 1e-6
"""Smallest accepted ratio of a point cloud's width across its main line to its length along it."""
DEGENERACY_TOL = 1e-9
"""Smallest accepted ratio of the DLT system's 8th to 1st singular value (Hartley-normalised)."""
AT_INFINITY_TOL = 1e-12
"""Smallest accepted |w| of a homogeneous point before dividing by it (relative)."""

Array = np.ndarray
PointMap = Callable[[Array], Array]


# --- small helpers -------------------------------------------------------------------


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


def _check_sigma(sigma_px: float) -> float:
    sigma = float(sigma_px)
    if not (math.isfinite(sigma) and sigma >= 0.0):
        raise VisionError(f"sigma_px must be a finite number >= 0, found {sigma_px!r}")
    return sigma


# --- the camera ----------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class PinholeCamera:
    """An ideal pinhole camera (no distortion) fixed in the cell.

    Attributes:
        fx_px, fy_px: focal lengths, px.
        cx_px, cy_px: principal point, px.
        width_px, height_px: image size, px; a pixel (u, v) is in view for
            ``0 <= u < width_px`` and ``0 <= v < height_px``.
        camera_in_base: shape (4, 4), pose of {V} in {O} (translation in m); {V}'s z
            axis is the optical axis, x along increasing u, y along increasing v.
    """

    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    width_px: int
    height_px: int
    camera_in_base: Array = field(repr=False)

    def __post_init__(self) -> None:
        for name in ("fx_px", "fy_px", "width_px", "height_px"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise VisionError(f"camera: {name} must be positive, found {value!r}")
        for name in ("cx_px", "cy_px"):
            if not math.isfinite(getattr(self, name)):
                raise VisionError(f"camera: {name} must be finite, found {getattr(self, name)!r}")
        pose = np.array(self.camera_in_base, dtype=float)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise VisionError(
                f"camera: camera_in_base must be a finite (4, 4) pose, found shape {pose.shape}"
            )
        rotation = pose[:3, :3]
        off = np.max(np.abs(rotation.T @ rotation - np.eye(3)))
        if off > ROTATION_TOL or np.linalg.det(rotation) < 0 or np.any(pose[3] != [0, 0, 0, 1]):
            raise VisionError(
                "camera: camera_in_base is not a rigid pose (rotation off orthonormal "
                f"by {off:.2g}, det {np.linalg.det(rotation):.3g}, last row {pose[3].tolist()})"
            )
        pose.setflags(write=False)
        object.__setattr__(self, "camera_in_base", pose)

    @classmethod
    def looking_down(
        cls,
        center_xy_m: tuple[float, float] = DEFAULT_CENTER_XY_M,
        plane_z_m: float = CONVEYOR_Z_M,
        height_above_plane_m: float = 0.9,
        width_px: int = 1280,
        height_px: int = 1024,
        focal_px: float = 1200.0,
    ) -> PinholeCamera:
        """A camera above ``center_xy_m`` looking straight down (along -z of {O}).

        {V}'s x axis is {O}'s x, its y axis is {O}'s -y, so the image is not mirrored;
        the principal point is the image centre and ``center_xy_m`` projects onto it.
        """
        if not height_above_plane_m > 0:
            raise VisionError(
                f"camera: height_above_plane_m must be positive, found {height_above_plane_m!r}"
            )
        camera_in_base = np.eye(4)
        camera_in_base[:3, :3] = np.diag([1.0, -1.0, -1.0])
        camera_in_base[:3, 3] = [center_xy_m[0], center_xy_m[1], plane_z_m + height_above_plane_m]
        return cls(
            focal_px, focal_px, width_px / 2, height_px / 2, width_px, height_px, camera_in_base
        )

    @property
    def intrinsics(self) -> Array:
        """Shape (3, 3): the intrinsic matrix K, px."""
        return np.array(
            [[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]]
        )

    @property
    def base_in_camera(self) -> Array:
        """Shape (4, 4): pose of {O} in {V}, m."""
        rotation, translation = self.camera_in_base[:3, :3], self.camera_in_base[:3, 3]
        pose = np.eye(4)
        pose[:3, :3] = rotation.T
        pose[:3, 3] = -rotation.T @ translation
        return pose

    def project(self, points_in_base: Array) -> Array:
        """Pixels of points of {O}.

        Args:
            points_in_base: shape (N, 3), m.

        Returns:
            Shape (N, 2), px: (u, v) in {I}.

        Raises:
            VisionError: a point is behind the camera or projects outside the image
                (the message names the first such point's index and its pixel).
        """
        points = _points(points_in_base, 3, "points_in_base")
        base_in_camera = self.base_in_camera
        points_in_camera = points @ base_in_camera[:3, :3].T + base_in_camera[:3, 3]
        depth_m = points_in_camera[:, 2]
        behind = np.flatnonzero(depth_m <= 0)
        if behind.size:
            i = behind[0]
            raise VisionError(
                f"point {i} {points[i].round(6).tolist()} m is behind the camera "
                f"(depth {depth_m[i]:.4g} m along the optical axis)"
            )
        pixels = _homogeneous_to_xy(points_in_camera @ self.intrinsics.T, "points_in_base")
        outside = np.flatnonzero(
            (pixels[:, 0] < 0)
            | (pixels[:, 0] >= self.width_px)
            | (pixels[:, 1] < 0)
            | (pixels[:, 1] >= self.height_px)
        )
        if outside.size:
            i = outside[0]
            raise VisionError(
                f"point {i} {points[i].round(6).tolist()} m projects to pixel "
                f"({pixels[i, 0]:.1f}, {pixels[i, 1]:.1f}) px, outside the "
                f"{self.width_px}x{self.height_px} px image"
            )
        return pixels

    def back_project_to_plane(self, pixels: Array, plane_z_m: float) -> Array:
        """Where the rays of pixels meet the plane ``z = plane_z_m`` of {O} (exact camera).

        Args:
            pixels: shape (N, 2), px.
            plane_z_m: height of the plane in {O}, m.

        Returns:
            Shape (N, 3), m, points of {O} with z = plane_z_m.

        Raises:
            VisionError: a ray is parallel to the plane or meets it behind the camera.
        """
        pixels = _points(pixels, 2, "pixels")
        rays_in_camera = np.column_stack(
            [
                (pixels[:, 0] - self.cx_px) / self.fx_px,
                (pixels[:, 1] - self.cy_px) / self.fy_px,
                np.ones(len(pixels)),
            ]
        )
        rays_in_base = rays_in_camera @ self.camera_in_base[:3, :3].T
        origin = self.camera_in_base[:3, 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            distance = (plane_z_m - origin[2]) / rays_in_base[:, 2]
        bad = np.flatnonzero(~(np.isfinite(distance) & (distance > 0)))
        if bad.size:
            i = bad[0]
            raise VisionError(
                f"pixel {i} ({pixels[i, 0]:.1f}, {pixels[i, 1]:.1f}) px: its ray does not meet "
                f"the plane z = {plane_z_m} m in front of the camera"
            )
        return origin + distance[:, None] * rays_in_base

    def plane_homography(self, plane_z_m: float) -> Homography:
        """The exact homography of the plane ``z = plane_z_m``: ``H = K [r1 r2 (z r3 + t)]``.

        ``[r1 r2 r3 | t]`` is the pose of {O} in {V}; a plane point (x, y, z) lands at
        ``x r1 + y r2 + (z r3 + t)`` in {V}. Normalised so that ``H[2, 2] = 1``.
        """
        base_in_camera = self.base_in_camera
        r1, r2, r3 = base_in_camera[:3, 0], base_in_camera[:3, 1], base_in_camera[:3, 2]
        t = base_in_camera[:3, 3]
        matrix = self.intrinsics @ np.column_stack([r1, r2, plane_z_m * r3 + t])
        if abs(matrix[2, 2]) <= AT_INFINITY_TOL * np.max(np.abs(matrix)):
            raise VisionError(
                f"the plane z = {plane_z_m} m passes through the camera's centre of projection"
            )
        return Homography(
            matrix / matrix[2, 2], rms_px=0.0, max_px=0.0, n_points=0, plane_z_m=plane_z_m
        )

    def ground_sample_m(self, plane_z_m: float) -> float:
        """Plane distance covered by one pixel at the principal point, m/px (depth / fx)."""
        centre = self.back_project_to_plane(np.array([[self.cx_px, self.cy_px]]), plane_z_m)[0]
        depth_m = (self.base_in_camera[:3, :3] @ centre + self.base_in_camera[:3, 3])[2]
        return float(depth_m / self.fx_px)


def add_pixel_noise(
    pixels: Array, rng: np.random.Generator, sigma_px: float = DEFAULT_SIGMA_PX
) -> Array:
    """Pixels plus independent Gaussian noise of standard deviation ``sigma_px`` on u and v.

    Args:
        pixels: shape (N, 2), px.
        rng: the seeded generator that draws the noise.
        sigma_px: standard deviation per coordinate, px (0 gives the pixels back).

    Returns:
        Shape (N, 2), px.
    """
    pixels = _points(pixels, 2, "pixels")
    sigma = _check_sigma(sigma_px)
    return pixels + rng.normal(0.0, sigma, size=pixels.shape) if sigma > 0 else pixels.copy()


def observe(
    camera: PinholeCamera,
    points_in_base: Array,
    rng: np.random.Generator,
    sigma_px: float = DEFAULT_SIGMA_PX,
) -> Array:
    """What the camera measures of points of {O}: their projections plus pixel noise, (N, 2) px."""
    return add_pixel_noise(camera.project(points_in_base), rng, sigma_px)


# --- the homography ------------------------------------------------------------------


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


# --- hand-eye calibration and the pick loop ------------------------------------------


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


@dataclass(frozen=True, eq=False)
class PickResult:
    """The outcome of the pick loop, one row per object.

    Attributes:
        objects_in_base: shape (M, 3), where the objects really are, m.
        pixels: shape (M, 2), what the camera measured, px.
        commands: shape (M, 3), where the robot was sent, m.
        reached: shape (M, 3), where the tool really ended, m.
        error_mm: shape (M,), ``|reached - object|``, mm.
    """

    objects_in_base: Array
    pixels: Array
    commands: Array
    reached: Array
    error_mm: Array

    @property
    def mean_mm(self) -> float:
        """Mean pick error, mm."""
        return float(np.mean(self.error_mm))

    @property
    def max_mm(self) -> float:
        """Largest pick error, mm."""
        return float(np.max(self.error_mm))

    @property
    def rms_mm(self) -> float:
        """Root mean square pick error, mm."""
        return float(np.sqrt(np.mean(self.error_mm**2)))

    def summary(self) -> dict[str, float]:
        """``{"n_objects", "mean_mm", "rms_mm", "max_mm"}``."""
        return {
            "n_objects": len(self.error_mm),
            "mean_mm": self.mean_mm,
            "rms_mm": self.rms_mm,
            "max_mm": self.max_mm,
        }


def pick_loop(
    camera: PinholeCamera,
    homography: Homography,
    objects_in_base: Array,
    move_to: PointMap,
    rng: np.random.Generator,
    sigma_px: float = DEFAULT_SIGMA_PX,
    *,
    plane_z_m: float | None = None,
) -> PickResult:
    """See each object, map it to the plane by ``H^-1``, send the robot there, measure the miss.

    Args:
        camera: the exact camera.
        homography: from :func:`calibrate_hand_eye`.
        objects_in_base: shape (M, 3), objects on the conveyor, m.
        move_to: (M, 3) commanded points, m -> (M, 3) where the true tool really ends, m.
        rng: seeded generator of the pixel noise.
        sigma_px: pixel noise, px per coordinate.
        plane_z_m: height commanded, m (default: ``homography.plane_z_m``).

    Returns:
        The :class:`PickResult`.
    """
    z = homography.plane_z_m if plane_z_m is None else plane_z_m
    if z is None:
        raise VisionError(
            "pick_loop: give plane_z_m, the homography does not know its plane's height"
        )
    objects = _points(objects_in_base, 3, "objects_in_base")
    pixels = observe(camera, objects, rng, sigma_px)
    commands = np.column_stack([homography.to_plane(pixels), np.full(len(objects), float(z))])
    reached = _mapped(move_to, commands, "move_to")
    error_mm = np.linalg.norm(reached - objects, axis=1) * 1e3
    return PickResult(objects, pixels, commands, reached, error_mm)


# --- the [camera] config section -----------------------------------------------------


def _number(d: Mapping, key: str, default: float, integer: bool = False) -> float:
    value = d.get(key, default)
    kind, types = ("an integer", (int,)) if integer else ("a number", (int, float))
    if isinstance(value, bool) or not isinstance(value, types):
        raise ConfigError(f"[camera] key {key!r} must be {kind}, found {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"[camera] key {key!r} must be finite, found {value!r}")
    return value if integer else float(value)


@dataclass(frozen=True)
class CameraSettings:
    """The ``[camera]`` config section, validated.

    Attributes:
        width_px, height_px: image size, px.
        focal_px: focal length (fx = fy), px; the principal point is the image centre.
        height_above_plane_m: camera centre above the conveyor plane, m.
        sigma_px: pixel noise per coordinate, px (0 allowed: a noise-free study).
        grid: the hand-eye grid is grid x grid points (>= 2).
        grid_size_m: side of the hand-eye grid, m.
        center_xy_m: plane point under the camera, and centre of the grid, m.
        plane_z_m: height of the conveyor plane in {O}, m.
    """

    width_px: int = 1280
    height_px: int = 1024
    focal_px: float = 1200.0
    height_above_plane_m: float = 0.9
    sigma_px: float = DEFAULT_SIGMA_PX
    grid: int = 5
    grid_size_m: float = 0.3
    center_xy_m: tuple[float, float] = DEFAULT_CENTER_XY_M
    plane_z_m: float = CONVEYOR_Z_M

    @classmethod
    def from_dict(cls, d: Mapping) -> CameraSettings:
        """Validate a ``[camera]`` table (missing keys take their defaults).

        Raises:
            ConfigError: one line naming the key: unknown (nearest key suggested), wrong
                type, non-positive value, or a grid that does not fit in the image.
        """
        if not isinstance(d, Mapping):
            raise ConfigError(f"[camera] must be a table, found {type(d).__name__}")
        names = [f.name for f in dataclasses.fields(cls)]
        for key in d:
            if key not in names:
                near = difflib.get_close_matches(str(key), names, n=1)
                hint = f"; did you mean {near[0]!r}?" if near else f"; valid keys: {names}"
                raise ConfigError(f"[camera] unknown key {key!r}{hint}")
        defaults = cls()
        values: dict[str, object] = {}
        for key in ("width_px", "height_px", "grid"):
            values[key] = _number(d, key, getattr(defaults, key), integer=True)
        for key in ("focal_px", "height_above_plane_m", "sigma_px", "grid_size_m", "plane_z_m"):
            values[key] = _number(d, key, getattr(defaults, key))
        for key in ("width_px", "height_px", "focal_px", "height_above_plane_m", "grid_size_m"):
            if values[key] <= 0:
                raise ConfigError(f"[camera] key {key!r} must be positive, found {values[key]!r}")
        if values["sigma_px"] < 0:
            raise ConfigError(f"[camera] key 'sigma_px' must be >= 0, found {values['sigma_px']!r}")
        if values["grid"] < 2:
            raise ConfigError(
                f"[camera] key 'grid' must be an integer >= 2, found {values['grid']!r}"
            )
        center = d.get("center_xy_m", defaults.center_xy_m)
        if (
            not isinstance(center, (list, tuple))
            or len(center) != 2
            or not all(
                isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
                for c in center
            )
        ):
            raise ConfigError(
                f"[camera] key 'center_xy_m' must be a list of 2 numbers, found {center!r}"
            )
        values["center_xy_m"] = (float(center[0]), float(center[1]))
        settings = cls(**values)
        settings._check_grid_in_view()
        return settings

    def _check_grid_in_view(self) -> None:
        view_w_m = self.width_px / self.focal_px * self.height_above_plane_m
        view_h_m = self.height_px / self.focal_px * self.height_above_plane_m
        if self.grid_size_m >= min(view_w_m, view_h_m):
            raise ConfigError(
                f"[camera] key 'grid_size_m' = {self.grid_size_m} m does not fit the camera's "
                f"view of "
                f"{view_w_m:.3f} x {view_h_m:.3f} m on the plane; make it smaller"
            )

    def build_camera(self) -> PinholeCamera:
        """The camera these settings describe, looking straight down at the plane."""
        return PinholeCamera.looking_down(
            self.center_xy_m,
            self.plane_z_m,
            self.height_above_plane_m,
            self.width_px,
            self.height_px,
            self.focal_px,
        )

    def grid_xy_m(self) -> Array:
        """Shape (grid * grid, 2): the hand-eye grid of plane points, m."""
        return hand_eye_grid(self.center_xy_m, self.grid_size_m, self.grid)
