"""Calibrating joint compliances with the geometry: the bound c >= 0, and what the fit says.

:func:`calibrate_compliant` fits a :class:`study.models.CompliantModel` with
:func:`calibrate`; the compliances are bounded below by zero by clipping: a compliance
fitted below zero is held at zero (its joint fixed in the model) and the fit redone,
until none is negative. (A negative compliance is a joint that stiffens under load:
unphysical; it is noise on a joint that gravity barely loads.) Before any fit, a joint
whose gravity torque spans less than :data:`study.models.MIN_TORQUE_SPAN_NM` over the
training rows is not loaded and stays at zero (joint 1, about the vertical; joint 6 with
the payload on its axis; a light wrist, a torso lift that carries the same weight in
every pose). Which of the others the data determine is the identifiability analysis'
call, as for every parameter.

:func:`compliance_summary` is the record: per joint the compliance (rad/Nm), its
standard deviation, the stiffness (Nm/rad) and whether it was fitted, not identifiable
or clipped.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from study.kinematics import Robot
from study.models import CompliantModel, KinematicModel

from ._calibrate import calibrate, model_inputs
from ._result import CalibrationResult
from ._settings import CalibrationSettings
from ._split import Split, split_rows

if TYPE_CHECKING:
    from study.measurements import Measurements

#: A clipped fit is redone at most this many times (once per joint of a long arm).
MAX_CLIPS = 12


def calibrate_compliant(
    robot: Robot,
    measurements: Measurements,
    settings: CalibrationSettings,
    model: CompliantModel,
    progress: bool = True,
    split: Split | None = None,
) -> CalibrationResult:
    """Calibrate a compliant model, holding at zero any compliance fitted below zero.

    Args:
        robot: a :class:`study.kinematics.Robot`.
        measurements: :class:`study.measurements.Measurements` (with ``payload_kg``).
        settings: :class:`CalibrationSettings`.
        model: a :class:`study.models.CompliantModel`.
        progress: show progress bars.
        split: the rows as :func:`split_rows` draws them for ``settings`` (else drawn here).

    Returns:
        The :class:`CalibrationResult` of the last fit; its model lists the clipped joints
        in ``fixed``, the joints the training rows do not load in ``unloaded``.
    """
    split = split or split_rows(len(measurements), settings.holdout, settings.seed)
    model = model.loaded_on(model_inputs(model, measurements)[split[0]])
    result = calibrate(robot, measurements, settings, model, progress, split)
    for _ in range(MAX_CLIPS):  # result.model is model: calibrate returns the model it fits
        compliance = model.compliance(result.x)
        negative = [j + 1 for j in range(len(compliance)) if compliance[j] < 0]
        if not negative:
            break
        model = model.with_fixed(negative)
        result = calibrate(robot, measurements, settings, model, progress, split)
    return result


def calibrate_model(
    robot: Robot,
    measurements: Measurements,
    settings: CalibrationSettings,
    model: KinematicModel,
    progress: bool = False,
    split: Split | None = None,
) -> CalibrationResult:
    """:func:`calibrate_compliant` for a compliant model, :func:`calibrate` for any other.

    The one fit of a candidate in cross-validation and model choice: a compliant
    candidate is judged as it is finally fitted, negative compliances clipped. ``split``:
    the rows as :func:`split_rows` draws them for ``settings``, if the caller drew them.
    """
    if isinstance(model, CompliantModel):
        return calibrate_compliant(robot, measurements, settings, model, progress, split)
    return calibrate(robot, measurements, settings, model, progress, split)


def compliance_summary(result: CalibrationResult) -> dict[str, Any]:
    """The fitted compliances, joint by joint, as ``compliance.json`` stores them.

    Returns:
        ``{"payload_com_in_tool_m": [...], "joints": [{"joint", "name", "compliance_rad_per_nm",
        "std_rad_per_nm", "stiffness_nm_per_rad", "status"}, ...]}``; status is
        ``"fitted"``, ``"not loaded"`` (its gravity torque hardly varies over the
        training rows: held at 0), ``"not identifiable"`` (the data do not determine it:
        held at 0) or ``"clipped"`` (fitted below zero: held at 0).
    """
    model = result.model
    if not isinstance(model, CompliantModel):
        raise TypeError(f"compliance_summary: the result of a CompliantModel, not {type(model)}")
    compliance = model.compliance(result.x)
    joints = []
    for j, value in enumerate(compliance):
        i = model.n_base + j
        if j + 1 in model.unloaded:
            status = "not loaded"
        elif j + 1 in model.fixed:
            status = "clipped"
        elif result.identified[i]:
            status = "fitted"
        else:
            status = "not identifiable"
        std = float(result.std[i]) if status == "fitted" and math.isfinite(result.std[i]) else None
        joints.append(
            {
                "joint": j + 1,
                "name": model.robot.joint_names[j],
                "compliance_rad_per_nm": float(value),
                "std_rad_per_nm": std,
                "stiffness_nm_per_rad": float(1.0 / value) if value > 0 else None,
                "status": status,
            }
        )
    return {
        "payload_com_in_tool_m": np.asarray(model.com_in_tool_m, float).tolist(),
        "joints": joints,
    }
