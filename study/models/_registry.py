"""Calibration models by name: building one for a data set, and one back from its description.

:func:`build_model` makes the parameterization a fit starts from (an unknown measurement
frame starts from a Kabsch alignment of the nominal tool points to the measured ones).
:data:`CANDIDATES` holds the standard models of cross-validation, simplest first, each a
``model_factory(robot, measurements)``, called on the training rows only:

``nominal``: the nominal arm and tool, the frame by Kabsch alignment (nothing fitted);
``frame+tool``: the measurement frame and the measured point, the arm held at nominal;
``theta+frame+tool``: plus the six joint zero offsets Δθ (those the data can see);
``dh+frame+tool``: plus every identifiable modified-D-H offset;
``complete+frame+tool``: the complete model (a 6-D error on every link), identifiable part.

:func:`frame_notes` says what a calibration with an unknown frame or tool cannot promise.
:func:`model_from_description` rebuilds a model from the ``describe()`` dict that
``parameters.json`` stores.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from study.errors import IdentificationError
from study.kinematics import Robot

from ._compliance import CompliantModel
from ._parameterization import Parameterization, kabsch
from ._protocol import KinematicModel
from ._subset import SubsetParameterization, frame_and_tool_only


def build_model(
    robot: Robot,
    measurements: Any,
    kind: str = "dh",
    measurement_frame: str = "known",
    tool_point: str = "known",
) -> Parameterization:
    """The parameterization for these measurements; an unknown frame starts from a Kabsch fit.

    Args:
        robot: a :class:`study.kinematics.Robot`.
        measurements: a :class:`study.measurements.Measurements` (``q``, ``positions_m``).
        kind: ``"dh"`` or ``"complete"``.
        measurement_frame: ``"known"`` or ``"unknown"``.
        tool_point: ``"known"`` or ``"unknown"``.

    Returns:
        The parameterization.

    Raises:
        IdentificationError: an unknown frame with points too few or on one line for
            the Kabsch start (naming the file).
    """
    base_in_measurement = None
    if measurement_frame == "unknown":
        try:
            base_in_measurement = kabsch(
                robot.tool_position(measurements.q), measurements.positions_m
            )
        except IdentificationError as error:
            raise IdentificationError(f"{measurements.source}: {error}") from None
    return Parameterization(robot, kind, base_in_measurement, measurement_frame, tool_point)


def _dh_frame_tool(robot: Robot, measurements: Any, kind: str = "dh") -> Parameterization:
    return build_model(robot, measurements, kind, "unknown", "unknown")


def _nominal(robot: Robot, measurements: Any) -> SubsetParameterization:
    return SubsetParameterization(
        build_model(robot, measurements, "dh", "unknown", "known"), [], "nominal"
    )


def _frame_tool(robot: Robot, measurements: Any) -> SubsetParameterization:
    return frame_and_tool_only(_dh_frame_tool(robot, measurements))


def _theta_frame_tool(robot: Robot, measurements: Any) -> SubsetParameterization:
    base = _dh_frame_tool(robot, measurements)
    free = [n for n in base.names if n.startswith(("frame_", "tool_", "d_theta_rad"))]
    return SubsetParameterization(base, free, "theta+frame+tool")


def _complete_frame_tool(robot: Robot, measurements: Any) -> Parameterization:
    return _dh_frame_tool(robot, measurements, "complete")


#: name -> model_factory(robot, measurements), simplest first. ``nominal`` fits nothing.
CANDIDATES: dict[str, Callable[[Robot, Any], KinematicModel]] = {
    "nominal": _nominal,
    "frame+tool": _frame_tool,
    "theta+frame+tool": _theta_frame_tool,
    "dh+frame+tool": _dh_frame_tool,
    "complete+frame+tool": _complete_frame_tool,
}


def frame_notes(parameterization: Any) -> list[str]:
    """What a compensation with this calibration can and cannot promise, one line each.

    An unknown measurement frame is fitted together with the arm, and the data cannot
    tell its rotation about (and shift along) joint 1's axis from joint 1's own offsets
    (with the complete model, more of joint 1's placement): those rest on their nominal
    (prior) value, so the calibrated base frame is fixed only up to joint 1's true error. An
    unknown tool point is a marker: the point put on the target is the marker, and the
    tool's rotation about it is not identified. Empty for a known frame and tool.

    Args:
        parameterization: the calibrated model (its ``measurement_frame``, ``tool_point``).
    """
    notes = []
    if parameterization.measurement_frame == "unknown":
        robot: Any = getattr(parameterization, "robot", None)
        if getattr(robot, "is_serial", False):
            then = f", then {robot.joint_names[1]}" if len(robot.joint_names) > 1 else ""
            notes.append(
                "the calibration's measurement frame was unknown: the data cannot tell the "
                "frame's pose from the placement errors of the joints nearest the base (a "
                "prismatic joint's zero is a shift along its axis, a revolute one's a rotation "
                f"about it; here {robot.joint_names[0]}, {robot.joint_kinds[0]}{then}; with "
                "the complete model, more of their placements), "
                "so the base frame rests there on their nominal values, and a target given in "
                "the base frame is reached only up to their true errors; calibrate with a known "
                "frame (--measurement-frame known) to compensate in the base frame"
            )
        elif parameterization.kind == "complete":
            notes.append(
                "the calibration's measurement frame was unknown: the data cannot tell the "
                "frame's pose from joint 1's whole placement error (its zero, its shift along "
                "and across its axis, its tilt), so the base frame rests on the nominal joint 1, "
                "and a target given in the base frame is reached only up to joint 1's true "
                "placement error (millimetres on a real arm); calibrate with a known frame "
                "(--measurement-frame known) to compensate in the base frame"
            )
        else:
            notes.append(
                "the calibration's measurement frame was unknown: the data cannot tell the "
                "frame's rotation about joint 1's axis (and shift along it) from joint 1's own "
                "zero, so the base frame rests there on the nominal joint 1, and a target given "
                "in the base frame is reached only up to joint 1's true zero error; calibrate "
                "with a known frame (--measurement-frame known) to compensate in the base frame"
            )
    if parameterization.tool_point == "unknown":
        notes.append(
            "the calibration's tool point was unknown: the point put on the target is the fitted "
            "marker, not the tool frame's origin, and the tool's rotation about it is not identified"
        )
    return notes


def _drift_from(robot: Robot, described: dict[str, Any], base: np.ndarray | None) -> KinematicModel:
    """The :class:`~study.models.DriftModel` of a description with ``drift``."""
    from ._drift import DriftModel

    rest = {k: v for k, v in described.items() if k != "drift"}
    drift = described["drift"]
    inner = model_from_description(robot, rest, base)
    return DriftModel(inner, drift["variable"], drift["reference"])


def model_from_description(
    robot: Robot, described: dict[str, Any], base_in_measurement: np.ndarray | None = None
) -> KinematicModel:
    """The parameterization a ``describe()`` dict names (as ``parameters.json`` stores it).

    A plain :class:`~study.models.Parameterization`, or a
    :class:`SubsetParameterization` of one when the dict lists ``free_parameters``;
    either wrapped in a :class:`~study.models.CompliantModel` when it has ``compliance``
    (a :class:`~study.models.HarmonicModel` with ``harmonics``, a
    :class:`~study.models.DriftModel` outermost with ``drift``).
    """
    if "drift" in described:  # the outermost wrapper
        return _drift_from(robot, described, base_in_measurement)
    if "harmonics" in described and "compliance" not in described:
        from ._harmonic import HarmonicModel

        rest = {k: v for k, v in described.items() if k != "harmonics"}
        harmonics = described["harmonics"]
        return HarmonicModel(
            model_from_description(robot, rest, base_in_measurement),
            harmonics["order"],
            harmonics["joints"],
        )
    if "compliance" in described:
        rest = {k: v for k, v in described.items() if k != "compliance"}
        compliance = described["compliance"]
        return CompliantModel(
            model_from_description(robot, rest, base_in_measurement),
            compliance["payload_com_in_tool_m"],
            compliance["fixed_joints"],
            compliance.get("unloaded_joints", ()),
        )
    frames = (described["measurement_frame"], described["tool_point"])
    if described["kind"] == "serial":  # a serial arm of any length (SerialParameterization)
        from ._serial_model import SerialParameterization

        scale = described.get("map_scale")
        base: Any = SerialParameterization(robot, *frames, base_in_measurement, scale)
    elif getattr(robot, "is_serial", False):  # the D-H offsets of a serial arm's derived table
        from ._serial_dh import SerialDHParameterization

        base = SerialDHParameterization(robot, *frames, base_in_measurement)
    else:
        base = Parameterization(
            robot,
            described["kind"],
            base_in_measurement,
            described["measurement_frame"],
            described["tool_point"],
        )
    if "free_parameters" not in described:
        return base
    return SubsetParameterization(
        base, described["free_parameters"], described.get("subset", "subset")
    )
