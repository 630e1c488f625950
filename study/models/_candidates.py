"""The models by name of each member of the family, for ``--model`` and cross-validation.

Every model is built from the rows it will fit (an unknown measurement frame starts from
their Kabsch alignment, :func:`~study.models.start_frame`), and the
simpler models are subsets of a full one, written once for every member:
the registration (:meth:`~study.models.BaseParameterization.registration`: the frame and
the marker) and the joints' axis offsets
(:meth:`~study.models.BaseParameterization.axis_offsets`) plus the registration.

On a six-row D-H table (:class:`~study.models.Parameterization`), :data:`CANDIDATES`,
simplest first, each a ``model_factory(robot, measurements)``:

``nominal``: the nominal arm and tool, the frame by Kabsch alignment (nothing fitted);
``frame+tool``: the measurement frame and the measured point, the arm held at nominal;
``theta+frame+tool``: plus the six joint zero offsets Δθ (those the data can see);
``dh+frame+tool``: plus every identifiable modified-D-H offset;
``complete+frame+tool``: the complete model (a 6-D error on every link), identifiable part.

Where the robot's links carry inertias (:func:`~study.kinematics.has_inertias`, the URs
and the Z1), :func:`with_compliance` adds ``NAME+compliance`` for the ``dh`` and
``complete`` models of :data:`COMPLIANT_BASES`: the joints twisting under gravity and
payload (:class:`~study.models.CompliantModel`), the D-H family's ``auto`` judging them
by the same rule as the geometric ones.

On any chain (:class:`~study.models.ChainParameterization`), :data:`SERIAL_CANDIDATES`, as
FIGAROH's levels on its TIAGo protocol:

``registration``: the measurement frame and the marker (9 parameters), the arm nominal;
``offsets``: plus each joint's offset along its axis;
``complete``: the joint-placement errors FIGAROH's ``full_params`` keeps (its structural
selection: QR with column pivoting of the unscaled Jacobian at nominal, on these rows);
``complete+map<s>``: every joint-placement error under a Gaussian prior of σ = s × (1 mm,
1 mrad), s in :data:`MAP_SCALES`; cross-validation on the training rows chooses s.

``dh`` (:data:`SERIAL_MODELS`, not a candidate of ``auto``): the paper's four D-H offsets
per joint on the table derived from the URDF's joint axes
(:class:`~study.models.ChainDHParameterization`).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

from study.kinematics import Robot, has_inertias

from ._chain_parameterization import (
    ChainParameterization,
    build_serial_dh_model,
    build_serial_model,
)
from ._compliance import CompliantModel
from ._dh_parameterization import Parameterization
from ._parameterization import BaseParameterization, start_frame
from ._protocol import KinematicModel
from ._subset import SubsetParameterization, frame_and_tool_only


def build_model(
    robot: Robot,
    measurements: Any,
    kind: str = "dh",
    measurement_frame: str = "known",
    tool_point: str = "known",
) -> Parameterization:
    """The D-H table's parameterization for these measurements (an unknown frame: Kabsch start).

    Args:
        robot: a :class:`study.kinematics.Robot` with a six-row D-H table.
        measurements: a :class:`study.measurements.Measurements` (``q``, ``positions_m``).
        kind: ``"dh"`` or ``"complete"``.
        measurement_frame: ``"known"`` or ``"unknown"``.
        tool_point: ``"known"`` or ``"unknown"``.

    Raises:
        IdentificationError: an unknown frame with points too few or on one line for
            the Kabsch start (naming the file).
    """
    start = start_frame(robot, measurements, measurement_frame)
    return Parameterization(robot, kind, start, measurement_frame, tool_point)


def offsets_and_registration(base: BaseParameterization, label: str) -> SubsetParameterization:
    """The joints' axis offsets, the frame and the marker of ``base`` free; the rest nominal."""
    return SubsetParameterization(base, base.axis_offsets() + base.registration(), label)


# --- the six-row D-H table ----------------------------------------------------------------
def _dh_frame_tool(robot: Robot, measurements: Any, kind: str = "dh") -> Parameterization:
    return build_model(robot, measurements, kind, "unknown", "unknown")


def _nominal(robot: Robot, measurements: Any) -> SubsetParameterization:
    return SubsetParameterization(
        build_model(robot, measurements, "dh", "unknown", "known"), [], "nominal"
    )


def _frame_tool(robot: Robot, measurements: Any) -> SubsetParameterization:
    return frame_and_tool_only(_dh_frame_tool(robot, measurements))


def _theta_frame_tool(robot: Robot, measurements: Any) -> SubsetParameterization:
    return offsets_and_registration(_dh_frame_tool(robot, measurements), "theta+frame+tool")


def _complete_frame_tool(robot: Robot, measurements: Any) -> Parameterization:
    return _dh_frame_tool(robot, measurements, "complete")


#: The D-H family's geometric candidates that it also offers with joint compliance.
COMPLIANT_BASES = ("dh", "complete", "dh+frame+tool", "complete+frame+tool")
#: The suffix of a candidate with the joints' compliances under gravity.
COMPLIANT = "+compliance"


def compliant_factory(factory: Any, com_in_tool_m: Any) -> Callable[[Any, Any], CompliantModel]:
    """``factory``'s models wrapped in a :class:`~study.models.CompliantModel`."""

    def build(robot: Any, measurements: Any) -> CompliantModel:
        return CompliantModel(factory(robot, measurements), com_in_tool_m)

    return build


def with_compliance(robot: Robot, candidates: dict[str, Any]) -> dict[str, Any]:
    """``candidates`` plus ``NAME+compliance`` of :data:`COMPLIANT_BASES`, where the links have inertias.

    Each compliant candidate's payload centre of mass is the robot file's
    (``payload_com_in_tool_m``); a robot without inertias gets the candidates as given.

    Example:
        >>> from study import load_robot
        >>> from study.models import CANDIDATES
        >>> [name for name in with_compliance(load_robot("ur5"), CANDIDATES) if "+c" in name]
        ['dh+frame+tool+compliance', 'complete+frame+tool+compliance']
    """
    out = dict(candidates)
    if not has_inertias(robot.model):
        return out
    com = robot.spec.payload_com_in_tool_m
    for name in COMPLIANT_BASES:
        if name in candidates:
            out[name + COMPLIANT] = compliant_factory(candidates[name], com)
    return out


#: name -> model_factory(robot, measurements), simplest first. ``nominal`` fits nothing.
CANDIDATES: dict[str, Callable[[Robot, Any], KinematicModel]] = {
    "nominal": _nominal,
    "frame+tool": _frame_tool,
    "theta+frame+tool": _theta_frame_tool,
    "dh+frame+tool": _dh_frame_tool,
    "complete+frame+tool": _complete_frame_tool,
}

# --- any chain ----------------------------------------------------------------------------
#: The prior scales tried by cross-validation (σ = s mm and s mrad on every joint error).
MAP_SCALES = (0.3, 1.0, 3.0, 10.0)
SERIAL_MODELS = ("registration", "offsets", "complete", "dh")
#: Pivots below this fraction of the first count as zero in the structural selection.
STRUCTURAL_RTOL = 1e-8


def structural_free(full: ChainParameterization, measurements: Any) -> list[str]:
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
    """The chain model ``name`` (one of :data:`SERIAL_MODELS`) for these measurements."""
    if name == "dh":
        return build_serial_dh_model(robot, measurements, measurement_frame, tool_point)
    scale = map_scale if name == "complete" else None
    full = build_serial_model(robot, measurements, measurement_frame, tool_point, scale)
    if name == "complete" and map_scale is not None:
        return full
    if name == "complete":
        return SubsetParameterization(full, structural_free(full, measurements), name)
    if name == "offsets":
        return offsets_and_registration(full, name)
    return SubsetParameterization(full, full.registration(), name)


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
