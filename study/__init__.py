"""Kinematic calibration of a serial arm from measured tool positions.

The paper's GA, least squares, identifiability, compensation. The names most users need
are here; each stage's subpackage has the rest (see ``docs/architecture.md``):
:mod:`study.kinematics`, :mod:`study.models`, :mod:`study.measurements`,
:mod:`study.calibration`, :mod:`study.compensation`, :mod:`study.export`,
:mod:`study.simulation`, :mod:`study.vision`, :mod:`study.experiment`, :mod:`study.viz`,
:mod:`study.cli`.

Example:
    >>> import numpy as np
    >>> from study import CalibrationSettings, Measurements, calibrate, load_robot
    >>> robot = load_robot("ur5")
    >>> q = robot.sample_configurations(30, np.random.default_rng(0))
    >>> truth = robot.tool_position(q) + [0.0, 0.0, 1e-3]  # a base 1 mm higher
    >>> data = Measurements.from_arrays(q, truth)
    >>> result = calibrate(robot, data, CalibrationSettings(method="lm"))
    >>> round(result.residuals["train"]["before"]["rms_mm"], 3)
    1.0
    >>> bool(result.residuals["train"]["after"]["rms_mm"] < 1e-6)
    True
"""

import os

# The matrices here are tall and thin (up to some 30 000 x 50). Threaded BLAS gains nothing
# on them and, on a busy 2-core machine or beside sweep workers, makes LAPACK's SVD and QR
# of a 15 000 x 24 Jacobian some 50 times slower (300 ms instead of 6 ms). One BLAS thread
# per process unless the user chose otherwise; this takes effect where NumPy is not loaded
# yet: the ``study`` command, sweep worker processes.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

from study.calibration import (  # noqa: E402
    CalibrationResult,
    CalibrationSettings,
    GASettings,
    analyse,
    calibrate,
    split_rows,
)
from study.compensation import compensate, solve_ik, tool_down_pose  # noqa: E402
from study.errors import (  # noqa: E402
    CompensationError,
    ConfigError,
    IdentificationError,
    MeasurementError,
    OutputError,
    RobotError,
    StudyError,
    VisionError,
)
from study.export import load_calibration, write_calibration  # noqa: E402
from study.kinematics import DHOffsets, DHTable, Robot, load_robot  # noqa: E402
from study.measurements import Measurements, read_mapping, read_measurements  # noqa: E402
from study.models import Parameterization, build_model  # noqa: E402

__all__ = [
    "CalibrationResult",
    "CalibrationSettings",
    "CompensationError",
    "ConfigError",
    "DHOffsets",
    "DHTable",
    "GASettings",
    "IdentificationError",
    "Measurements",
    "MeasurementError",
    "OutputError",
    "Parameterization",
    "Robot",
    "RobotError",
    "StudyError",
    "VisionError",
    "analyse",
    "build_model",
    "calibrate",
    "compensate",
    "load_calibration",
    "load_robot",
    "read_mapping",
    "read_measurements",
    "solve_ik",
    "split_rows",
    "tool_down_pose",
    "write_calibration",
]
