"""Measurement files: column mappings, the validated container, the strict reader."""

from ._checks import (
    JOINT_LIMIT_TOL_RAD,
    MIN_PLAUSIBLE_SPREAD_M,
    MM_PER_M,
    QUATERNION_NORM_TOL,
    REACH_FACTOR,
    REACH_MARGIN_M,
)
from ._container import Measurements
from ._mapping import (
    COLUMN_KEYS,
    FIGAROH_UR10E_MAPPING,
    IGNORE_ALL,
    JOINT_KEYS,
    OPTION_KEYS,
    ORIENTATION_COLUMNS,
    ORIENTATIONS,
    POSITION_KEYS,
    QUATERNION_KEYS,
    ROTVEC_KEYS,
    RPY_CONVENTIONS,
    RPY_KEYS,
    UNIT_TO_M,
    Mapping,
    available_mappings,
    read_mapping,
)
from ._reader import FRAMES, read_measurements

__all__ = [
    "COLUMN_KEYS",
    "FIGAROH_UR10E_MAPPING",
    "FRAMES",
    "IGNORE_ALL",
    "JOINT_KEYS",
    "JOINT_LIMIT_TOL_RAD",
    "MIN_PLAUSIBLE_SPREAD_M",
    "MM_PER_M",
    "Mapping",
    "Measurements",
    "OPTION_KEYS",
    "ORIENTATIONS",
    "ORIENTATION_COLUMNS",
    "POSITION_KEYS",
    "QUATERNION_KEYS",
    "QUATERNION_NORM_TOL",
    "REACH_FACTOR",
    "REACH_MARGIN_M",
    "ROTVEC_KEYS",
    "RPY_CONVENTIONS",
    "RPY_KEYS",
    "UNIT_TO_M",
    "available_mappings",
    "read_mapping",
    "read_measurements",
]
