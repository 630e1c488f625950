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
from typing import TYPE_CHECKING

# The matrices here are tall and thin (up to some 30 000 x 50). Threaded BLAS gains nothing
# on them and, on a busy 2-core machine or beside sweep workers, makes LAPACK's SVD and QR
# of a 15 000 x 24 Jacobian some 50 times slower (300 ms instead of 6 ms). One BLAS thread
# per process unless the user chose otherwise; this takes effect where NumPy is not loaded
# yet: the ``study`` command, sweep worker processes.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

from study.errors import (  # noqa: E402 (light: imported now)
    CompensationError,
    ConfigError,
    IdentificationError,
    MeasurementError,
    OutputError,
    RobotError,
    StudyError,
    VisionError,
)

if TYPE_CHECKING:
    from study.calibration import (
        CalibrationResult,
        CalibrationSettings,
        GASettings,
        analyse,
        calibrate,
        split_rows,
    )
    from study.compensation import compensate, solve_ik, tool_down_pose
    from study.export import load_calibration, write_calibration
    from study.kinematics import DHOffsets, DHTable, Robot, load_robot
    from study.measurements import Measurements, read_mapping, read_measurements
    from study.models import Parameterization, build_model

#: Where each public name lives: imported on first use, so that ``python -m study`` and
#: ``import study.cli`` start without the numerical stack (a command imports what it uses,
#: and ``study calibrate`` starts its figures' process before that, see study.viz).
_NAMES = {
    "CalibrationResult": "study.calibration",
    "CalibrationSettings": "study.calibration",
    "GASettings": "study.calibration",
    "analyse": "study.calibration",
    "calibrate": "study.calibration",
    "split_rows": "study.calibration",
    "compensate": "study.compensation",
    "solve_ik": "study.compensation",
    "tool_down_pose": "study.compensation",
    "load_calibration": "study.export",
    "write_calibration": "study.export",
    "DHOffsets": "study.kinematics",
    "DHTable": "study.kinematics",
    "Robot": "study.kinematics",
    "load_robot": "study.kinematics",
    "Measurements": "study.measurements",
    "read_mapping": "study.measurements",
    "read_measurements": "study.measurements",
    "Parameterization": "study.models",
    "build_model": "study.models",
}


def __getattr__(name: str):
    """A public name, its subpackage imported now (see ``_NAMES``)."""
    import importlib

    if name in _NAMES:
        return getattr(importlib.import_module(_NAMES[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
