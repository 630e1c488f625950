"""One exception base for everything the package refuses, with a few kinds.

Every message names the bad value (file, row, column or key), what was found and
what would be right. The command line prints ``str(error)`` as one line on stderr
and exits with status 2.
"""

from __future__ import annotations


class StudyError(Exception):
    """Base of every error the package raises on purpose (bad input, not a bug)."""

    exit_code = 2

    def __str__(self) -> str:
        """The message on one line, always."""
        return " ".join(super().__str__().split())


class ConfigError(StudyError):
    """A config or robot description file is missing, malformed or out of range."""


class RobotError(StudyError):
    """A URDF or robot description cannot give the model that was asked for."""


class MeasurementError(StudyError):
    """A measurement file is malformed, or its data cannot support the fit."""


class IdentificationError(StudyError):
    """The identification cannot be done with these data (rank, too few rows)."""


class CompensationError(StudyError):
    """A commanded pose cannot be reached (outside workspace or joint limits)."""


class OutputError(StudyError):
    """An output path exists already, or cannot be written."""


class VisionError(StudyError):
    """The camera cannot see a point, or the correspondences cannot give a homography."""
