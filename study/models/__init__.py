"""Calibration models: parameterizations of the robot's error and the symbolic error model."""

from ._errormodel import (
    SymbolicModel,
    first_order_check,
    linearisation_check,
    measured_points_by_pinocchio,
)
from ._orientation import WithOrientation
from ._parameterization import (
    ERROR_AXES,
    FRAME_SIGMA,
    KINDS_OF_MODEL,
    TOOL_POINT_SIGMA_M,
    Parameterization,
    kabsch,
)
from ._protocol import MEMBERS, AtPoses, KinematicModel
from ._registry import CANDIDATES, build_model, frame_notes, model_from_description
from ._subset import SubsetParameterization, frame_and_tool_only

__all__ = [
    "AtPoses",
    "CANDIDATES",
    "ERROR_AXES",
    "FRAME_SIGMA",
    "KINDS_OF_MODEL",
    "KinematicModel",
    "MEMBERS",
    "Parameterization",
    "SubsetParameterization",
    "SymbolicModel",
    "TOOL_POINT_SIGMA_M",
    "WithOrientation",
    "build_model",
    "first_order_check",
    "frame_and_tool_only",
    "frame_notes",
    "kabsch",
    "linearisation_check",
    "measured_points_by_pinocchio",
    "model_from_description",
]
