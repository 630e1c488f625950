"""A fixed pinhole camera of the cell: projection, back-projection, its plane homography.

Frames, as in the paper: base {O}, camera {V}, image {I}. Lengths in m, image
coordinates in px.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from study.errors import VisionError

from ._homography import AT_INFINITY_TOL, Array, Homography, _homogeneous_to_xy, _points

CONVEYOR_Z_M = 0.1325
"""Height of the conveyor plane in {O}, m (points A and B of the paper lie on it)."""
DEFAULT_CENTER_XY_M = (0.47, 0.13)
"""Plane point under the default camera's optical axis, m: A and B are both in view."""
DEFAULT_SIGMA_PX = 0.1
ROTATION_TOL = 1e-9
"""Largest accepted deviation of ``camera_in_base``'s rotation from orthonormal."""


def _check_sigma(sigma_px: float) -> float:
    sigma = float(sigma_px)
    if not (math.isfinite(sigma) and sigma >= 0.0):
        raise VisionError(f"sigma_px must be a finite number >= 0, found {sigma_px!r}")
    return sigma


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
