"""What a fit fits: the poses a model takes, and the targets it is fitted to.

:func:`model_inputs` reads a model's declared inputs through its type
(:class:`study.models.WithInputs`, :class:`study.models.DriftModel`); every stage that
evaluates a model on measured rows (the fit, cross-validation, the model choice, the
held-out check, a re-registration) takes its poses from here.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from study.errors import IdentificationError
from study.models import DriftModel, KinematicModel, Parameterization, WithInputs, drift_column

from ._settings import CalibrationSettings

if TYPE_CHECKING:
    from study.measurements import Measurements


def model_inputs(model: KinematicModel, measurements: Measurements) -> np.ndarray:
    """The poses the model takes: the joint angles (N, 6), or with the payloads (N, 7).

    A :class:`study.models.WithInputs` (a compliance model, which needs each row's
    payload) gets what its ``inputs(q, payload_kg)`` makes of them; a :class:`study.models.DriftModel` its
    wrapped model's poses with the rows' drift variable appended; any other the joint angles.

    Raises:
        MeasurementError: a drift model and a file without its column (naming the file).
    """
    if isinstance(model, DriftModel):  # the wrapped model's poses, then the drift variable
        poses = model_inputs(model.base, measurements)
        return model.with_column(poses, drift_column(measurements, model.variable))
    if isinstance(model, WithInputs):
        return model.inputs(measurements.q, measurements.payload_kg)
    return measurements.q


def fit_targets(
    model: KinematicModel, measurements: Measurements, settings: CalibrationSettings
) -> tuple[KinematicModel, np.ndarray]:
    """The model the fit sees and what it fits: positions, or positions and orientations."""
    if settings.orientation_weight_mm_per_deg == 0:
        return model, measurements.positions_m
    where = str(measurements.source)
    if measurements.quaternions is None:
        raise IdentificationError(
            f"{where}: an orientation weight was given but the file has no orientation "
            "columns (qw,qx,qy,qz, or a mapping's roll,pitch,yaw / rx,ry,rz)"
        )
    if not isinstance(model, Parameterization):  # the dh and complete models' poses
        raise IdentificationError(
            f"{where}: orientations can be fitted with the dh and complete models, not {model.describe()}"
        )
    from study.models import WithOrientation

    weight_m = settings.orientation_weight_mm_per_deg * 1e-3 / math.radians(1.0)
    fit_model = WithOrientation(model, weight_m)
    return fit_model, fit_model.targets(measurements.positions_m, measurements.quaternions)
