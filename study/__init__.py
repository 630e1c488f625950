"""Kinematic calibration of a 6R arm: the paper's GA, least squares, identifiability, compensation."""

from .dh import DHOffsets, DHTable
from .errors import (
    CompensationError,
    ConfigError,
    IdentificationError,
    MeasurementError,
    OutputError,
    RobotError,
    StudyError,
)
from .robot import Robot, load_robot

__all__ = [
    "CompensationError",
    "ConfigError",
    "DHOffsets",
    "DHTable",
    "IdentificationError",
    "MeasurementError",
    "OutputError",
    "Robot",
    "RobotError",
    "StudyError",
    "load_robot",
]
