"""Figures: matplotlib plots and the meshcat scene."""

from typing import TYPE_CHECKING

from ._background import FigureProcess
from ._calibration_plots import error_map_plot, errors_plot, parameters_plot
from ._figure import new_figure, save_figure
from ._plan_plot import plan_plot
from ._plots import (
    offsets_plot,
    sweep_plot,
    trials_plot,
    vision_plot,
    workspace_plot,
)
from ._study import calibration_figures, convergence_plot, study_figures, study_scene

if TYPE_CHECKING:
    from ._demo import DEMO_Q_A, DEMO_Q_B, DEMO_TARGETS_M, demo_scene
    from ._framing import CAMERA_AZIMUTH_DEG, CAMERA_ELEVATION_DEG, CAMERA_FOV_DEG
    from ._inputs import (
        SceneFrame,
        SceneMarker,
        SceneRobot,
        compensated_posture,
        tool_marker,
    )
    from ._legend import (
        AXIS_COLORS,
        ELLIPSOID_COLOR,
        ERROR_COLOR,
        GRID_CELL_M,
        MARKER_COLOR,
        POINT_COLOR,
        POSTURE_COLORS,
        POSTURE_OPACITY,
        TARGET_COLOR,
    )
    from ._meshes import CREASE_DEG, crease_normals
    from ._page import external_urls
    from ._scene import HALO_M, write_scene
    from ._screenshot import CHROMIUM_FLAGS, find_chromium, screenshot

#: The scene's names, by module: imported on first use, since meshcat (imported by the
#: scene modules) takes 0.2 s and a calibration's plots need none of it.
_SCENE = {
    "_demo": ("DEMO_Q_A", "DEMO_Q_B", "DEMO_TARGETS_M", "demo_scene"),
    "_framing": ("CAMERA_AZIMUTH_DEG", "CAMERA_ELEVATION_DEG", "CAMERA_FOV_DEG"),
    "_inputs": (
        "SceneFrame",
        "SceneMarker",
        "SceneRobot",
        "compensated_posture",
        "tool_marker",
    ),
    "_legend": (
        "AXIS_COLORS",
        "ELLIPSOID_COLOR",
        "ERROR_COLOR",
        "GRID_CELL_M",
        "MARKER_COLOR",
        "POINT_COLOR",
        "POSTURE_COLORS",
        "POSTURE_OPACITY",
        "TARGET_COLOR",
    ),
    "_meshes": ("CREASE_DEG", "crease_normals"),
    "_page": ("external_urls",),
    "_scene": ("HALO_M", "write_scene"),
    "_screenshot": ("CHROMIUM_FLAGS", "find_chromium", "screenshot"),
}


def __getattr__(name: str):
    """A scene name, its module imported now (see ``_SCENE``)."""
    import importlib

    for module, names in _SCENE.items():
        if name in names:
            return getattr(importlib.import_module(f"{__name__}.{module}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "FigureProcess",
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
    "MARKER_COLOR",
    "POINT_COLOR",
    "POSTURE_COLORS",
    "POSTURE_OPACITY",
    "SceneFrame",
    "SceneMarker",
    "SceneRobot",
    "TARGET_COLOR",
    "calibration_figures",
    "compensated_posture",
    "tool_marker",
    "convergence_plot",
    "error_map_plot",
    "errors_plot",
    "new_figure",
    "parameters_plot",
    "save_figure",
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
