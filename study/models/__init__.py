"""Calibration models: parameterizations of the robot's error and the symbolic error model."""

from ._errormodel import (
    SymbolicModel,
    first_order_check,
    linearisation_check,
    measured_points_by_pinocchio,
)
from ._parameterization import (
    ERROR_AXES,
    FRAME_SIGMA,
    KINDS_OF_MODEL,
    TOOL_POINT_SIGMA_M,
    AtPoses,
    Parameterization,
    WithOrientation,
    dh_link,
    error_transform,
    kabsch,
)

__all__ = [
    "AtPoses",
    "ERROR_AXES",
    "FRAME_SIGMA",
    "KINDS_OF_MODEL",
    "Parameterization",
    "SymbolicModel",
    "TOOL_POINT_SIGMA_M",
    "WithOrientation",
    "dh_link",
    "error_transform",
    "first_order_check",
    "kabsch",
    "linearisation_check",
    "measured_points_by_pinocchio",
]
