"""A model's description, both ways: what it cannot promise, and the model back from it.

:func:`frame_notes` says what a calibration with an unknown frame or tool cannot promise.
:func:`model_from_description` rebuilds a model of any member of the family (and its
wrappers) from the ``describe()`` dict that ``parameters.json`` stores.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from study.kinematics import Robot

from ._chain_parameterization import ChainDHParameterization, ChainParameterization
from ._compliance import CompliantModel
from ._dh_parameterization import Parameterization
from ._drift import DriftModel
from ._harmonic import HarmonicModel
from ._parameterization import BaseParameterization
from ._protocol import KinematicModel
from ._subset import SubsetParameterization


def frame_notes(parameterization: KinematicModel) -> list[str]:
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
        robot: Robot = parameterization.robot
        if robot.dh is None:  # no six-row D-H table: the chain's own joints name the note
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
    base: BaseParameterization
    if described["kind"] == "serial":  # a chain of any length (ChainParameterization)
        scale = described.get("map_scale")
        base = ChainParameterization(robot, *frames, base_in_measurement, scale)
    elif robot.dh is None:  # the D-H offsets of a chain's derived table (any length)
        base = ChainDHParameterization(robot, *frames, base_in_measurement)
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
