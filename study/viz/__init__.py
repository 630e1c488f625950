"""Figures: matplotlib plots and the meshcat scene."""

from ._demo import DEMO_Q_A, DEMO_Q_B, DEMO_TARGETS_M, demo_scene
from ._framing import CAMERA_AZIMUTH_DEG, CAMERA_ELEVATION_DEG, CAMERA_FOV_DEG
from ._inputs import SceneFrame, SceneRobot, compensated_posture
from ._legend import (
    AXIS_COLORS,
    ELLIPSOID_COLOR,
    ERROR_COLOR,
    GRID_CELL_M,
    POINT_COLOR,
    POSTURE_COLORS,
    POSTURE_OPACITY,
    TARGET_COLOR,
)
from ._meshes import CREASE_DEG, crease_normals
from ._page import external_urls
from ._plan_plot import plan_plot
from ._plots import (
    convergence_plot,
    offsets_plot,
    sweep_plot,
    trials_plot,
    vision_plot,
    workspace_plot,
)
from ._scene import HALO_M, write_scene
from ._screenshot import CHROMIUM_FLAGS, find_chromium, screenshot
from ._study import calibration_figures, study_figures, study_scene

__all__ = [
    "plan_plot",
    "AXIS_COLORS",
    "CAMERA_AZIMUTH_DEG",
    "CAMERA_ELEVATION_DEG",
    "CAMERA_FOV_DEG",
    "CHROMIUM_FLAGS",
    "CREASE_DEG",
    "DEMO_Q_A",
    "DEMO_Q_B",
    "DEMO_TARGETS_M",
    "ELLIPSOID_COLOR",
    "ERROR_COLOR",
    "GRID_CELL_M",
    "HALO_M",
    "POINT_COLOR",
    "POSTURE_COLORS",
    "POSTURE_OPACITY",
    "SceneFrame",
    "SceneRobot",
    "TARGET_COLOR",
    "calibration_figures",
    "compensated_posture",
    "convergence_plot",
    "crease_normals",
    "demo_scene",
    "external_urls",
    "find_chromium",
    "offsets_plot",
    "screenshot",
    "study_figures",
    "study_scene",
    "sweep_plot",
    "trials_plot",
    "vision_plot",
    "workspace_plot",
    "write_scene",
]
