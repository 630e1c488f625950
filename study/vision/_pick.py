"""The pick loop: see each object, map it to the plane by ``H^-1``, go there, measure."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from study.errors import VisionError

from ._camera import DEFAULT_SIGMA_PX, PinholeCamera, observe
from ._handeye import PointMap, _mapped
from ._homography import Array, Homography, _points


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
