"""The calibration models of a serial arm by name, for ``--model`` and cross-validation.

:data:`SERIAL_CANDIDATES` maps a name to a ``model_factory(robot, measurements)`` (called
on the training rows only: an unknown frame starts from their Kabsch alignment), simplest
first, as FIGAROH's levels on its TIAGo protocol:

``registration``: the measurement frame and the marker (9 parameters), the arm nominal;
``offsets``: plus each joint's offset along its axis;
``complete``: the joint-placement errors FIGAROH's ``full_params`` keeps (its structural
selection: QR with column pivoting of the unscaled Jacobian at nominal, on these rows);
``complete+map<s>``: every joint-placement error under a Gaussian prior of σ = s × (1 mm,
1 mrad), s in :data:`MAP_SCALES`; cross-validation on the training rows chooses s.

``dh`` (:data:`SERIAL_MODELS`, not a candidate of ``auto``): the paper's four D-H offsets
per joint on the table derived from the URDF's joint axes (:class:`SerialDHParameterization`).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

from study.kinematics import has_inertias

from ._compliance import CompliantModel
from ._serial_dh import build_serial_dh_model
from ._serial_model import SerialParameterization, build_serial_model
from ._subset import SubsetParameterization

#: The prior scales tried by cross-validation (σ = s mm and s mrad on every joint error).
MAP_SCALES = (0.3, 1.0, 3.0, 10.0)
SERIAL_MODELS = ("registration", "offsets", "complete", "dh")
#: Pivots below this fraction of the first count as zero in the structural selection.
STRUCTURAL_RTOL = 1e-8


def _free(model: SerialParameterization, name: str) -> list[str]:
    """The free parameters of the subset ``name`` of the full serial model."""
    keep = [n for n in model.names if n.startswith(("tool_", "frame_"))]
    if name == "registration":
        return keep
    axes = {"revolute": "rz_rad", "prismatic": "dz_m"}
    robot = model.robot
    joints = [f"{j}_{axes[k]}" for j, k in zip(robot.joint_names, robot.joint_kinds, strict=True)]
    return joints + keep


def structural_free(full: SerialParameterization, measurements: Any) -> list[str]:
    """The parameters FIGAROH's structural selection keeps: QR with pivoting, unscaled.

    The identification Jacobian of the full model at zero on these rows, its columns as
    they are (m and rad: a length error and a rotation of a lever of about 1 m weigh
    alike), pivoted by QR; the first rank columns are free, in the model's order.
    """
    import scipy.linalg

    jacobian = full.jacobians(measurements.q, np.zeros(full.n)).reshape(-1, full.n)
    _, triangular, pivots = scipy.linalg.qr(jacobian, mode="economic", pivoting=True)
    diagonal = np.abs(np.diag(triangular))
    rank = int(np.sum(diagonal > STRUCTURAL_RTOL * diagonal[0]))
    return [full.names[i] for i in sorted(pivots[:rank])]


def serial_model(
    robot: Any,
    measurements: Any,
    name: str,
    measurement_frame: str = "unknown",
    tool_point: str = "unknown",
    map_scale: float | None = None,
) -> Any:
    """The serial model ``name`` (one of :data:`SERIAL_MODELS`) for these measurements."""
    if name == "dh":
        return build_serial_dh_model(robot, measurements, measurement_frame, tool_point)
    scale = map_scale if name == "complete" else None
    full = build_serial_model(robot, measurements, measurement_frame, tool_point, scale)
    if name == "complete" and map_scale is not None:
        return full
    if name == "complete":
        return SubsetParameterization(full, structural_free(full, measurements), name)
    return SubsetParameterization(full, _free(full, name), name)


def _factory(name: str, map_scale: float | None = None) -> Callable[[Any, Any], Any]:
    return partial(serial_model, name=name, map_scale=map_scale)


#: name -> model_factory(robot, measurements), simplest first.
SERIAL_CANDIDATES: dict[str, Callable[[Any, Any], Any]] = {
    "registration": _factory("registration"),
    "offsets": _factory("offsets"),
    "complete": _factory("complete"),
    **{f"complete+map{s:g}": _factory("complete", s) for s in MAP_SCALES},
}


def compliant_serial_model(
    robot: Any,
    measurements: Any,
    measurement_frame: str = "unknown",
    tool_point: str = "unknown",
    map_scale: float | None = None,
) -> CompliantModel:
    """The structural ``complete`` model with the compliances of the joints these rows load.

    The joints twist under the arm's own weight (and each row's payload): a compliance
    per joint, held at zero where the rows' gravity torque hardly varies
    (:meth:`CompliantModel.loaded_on`); the fit clips the negative ones.
    """
    base = serial_model(robot, measurements, "complete", measurement_frame, tool_point, map_scale)
    model = CompliantModel(base)
    return model.loaded_on(model.inputs(measurements.q, measurements.payload_kg))


def serial_candidates(robot: Any) -> dict[str, Callable[[Any, Any], Any]]:
    """:data:`SERIAL_CANDIDATES`, and ``complete+compliance`` when the URDF has inertias."""
    candidates = dict(SERIAL_CANDIDATES)
    if has_inertias(robot.model):
        candidates["complete+compliance"] = compliant_serial_model
        for scale in MAP_SCALES:
            factory = partial(compliant_serial_model, map_scale=scale)
            candidates[f"complete+map{scale:g}+compliance"] = factory
    return candidates
