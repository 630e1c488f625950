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

from ._camera import (
    CONVEYOR_Z_M,
    DEFAULT_CENTER_XY_M,
    DEFAULT_SIGMA_PX,
    ROTATION_TOL,
    PinholeCamera,
    add_pixel_noise,
    observe,
)
from ._handeye import PointMap, calibrate_hand_eye, hand_eye_grid, homography_report
from ._homography import (
    AT_INFINITY_TOL,
    COLLINEARITY_TOL,
    DEGENERACY_TOL,
    Array,
    Homography,
    estimate_homography,
)
from ._pick import PickResult, pick_loop
from ._pick_study import RANDOM_PICKS, vision_section
from ._settings import CameraSettings

__all__ = [
    "AT_INFINITY_TOL",
    "Array",
    "COLLINEARITY_TOL",
    "CONVEYOR_Z_M",
    "CameraSettings",
    "DEFAULT_CENTER_XY_M",
    "DEFAULT_SIGMA_PX",
    "DEGENERACY_TOL",
    "Homography",
    "PickResult",
    "PinholeCamera",
    "PointMap",
    "RANDOM_PICKS",
    "ROTATION_TOL",
    "add_pixel_noise",
    "calibrate_hand_eye",
    "estimate_homography",
    "hand_eye_grid",
    "homography_report",
    "observe",
    "pick_loop",
    "vision_section",
]
