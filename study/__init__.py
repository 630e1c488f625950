"""Kinematic calibration of a 6R arm: the paper's GA, least squares, identifiability, compensation."""

import os

# The matrices here are tall and thin (up to some 30 000 x 50). Threaded BLAS gains nothing
# on them and, on a busy 2-core machine or beside sweep workers, makes LAPACK's SVD and QR
# of a 15 000 x 24 Jacobian some 50 times slower (300 ms instead of 6 ms). One BLAS thread
# per process unless the user chose otherwise; this takes effect where NumPy is not loaded
# yet: the ``study`` command, sweep worker processes.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

from study.kinematics import DHOffsets, DHTable, Robot, load_robot  # noqa: E402

from .errors import (
    CompensationError,
    ConfigError,
    IdentificationError,
    MeasurementError,
    OutputError,
    RobotError,
    StudyError,
)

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
