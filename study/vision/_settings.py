"""The ``[camera]`` config section: the camera, its noise and the hand-eye grid, validated."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass

from study.errors import ConfigError
from study.validation import check_keys, is_number, type_ok

from ._camera import CONVEYOR_Z_M, DEFAULT_CENTER_XY_M, DEFAULT_SIGMA_PX, PinholeCamera
from ._handeye import hand_eye_grid
from ._homography import Array

WHERE = "[camera]"
"""How messages name the section; the study's config loader puts the file in front."""
_INTEGERS = ("width_px", "height_px", "grid")
_NUMBERS = ("focal_px", "height_above_plane_m", "sigma_px", "grid_size_m", "plane_z_m")
_POSITIVE = ("width_px", "height_px", "focal_px", "height_above_plane_m", "grid_size_m")


def _number(d: Mapping, key: str, default: float, integer: bool = False) -> float:
    """``d[key]`` (or ``default``) checked to be an int (``integer``) or a finite number."""
    value = d.get(key, default)
    ok, kind = (type_ok(value, int), "an integer") if integer else (is_number(value), "a number")
    if not ok:
        raise ConfigError(f"{WHERE} key {key!r} must be {kind}, found {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{WHERE} key {key!r} must be finite, found {value!r}")
    return value if integer else float(value)


def _check_ranges(values: dict[str, float]) -> None:
    """Refuse a non-positive size, a negative noise or a grid of fewer than 2 x 2 points."""
    for key in _POSITIVE:
        if values[key] <= 0:
            raise ConfigError(f"{WHERE} key {key!r} must be positive, found {values[key]!r}")
    if values["sigma_px"] < 0:
        raise ConfigError(f"{WHERE} key 'sigma_px' must be >= 0, found {values['sigma_px']!r}")
    if values["grid"] < 2:
        raise ConfigError(f"{WHERE} key 'grid' must be an integer >= 2, found {values['grid']!r}")


def _center(value: object) -> tuple[float, float]:
    """``center_xy_m`` as two floats, or a ConfigError."""
    if (
        not isinstance(value, (list, tuple))
        or len(value) != 2
        or not all(type_ok(c, float) for c in value)
    ):
        raise ConfigError(f"{WHERE} key 'center_xy_m' must be a list of 2 numbers, found {value!r}")
    return (float(value[0]), float(value[1]))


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
            raise ConfigError(f"{WHERE} must be a table, found {type(d).__name__}")
        check_keys(d, [f.name for f in dataclasses.fields(cls)], WHERE, sep=" ")
        defaults = cls()
        values: dict[str, object] = {}
        for key in _INTEGERS:
            values[key] = _number(d, key, getattr(defaults, key), integer=True)
        for key in _NUMBERS:
            values[key] = _number(d, key, getattr(defaults, key))
        _check_ranges(values)
        values["center_xy_m"] = _center(d.get("center_xy_m", defaults.center_xy_m))
        settings = cls(**values)
        settings._check_grid_in_view()
        return settings

    def _check_grid_in_view(self) -> None:
        view_w_m = self.width_px / self.focal_px * self.height_above_plane_m
        view_h_m = self.height_px / self.focal_px * self.height_above_plane_m
        if self.grid_size_m >= min(view_w_m, view_h_m):
            raise ConfigError(
                f"{WHERE} key 'grid_size_m' = {self.grid_size_m} m does not fit the camera's "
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
