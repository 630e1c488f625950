"""Calibration models: parameterizations of the robot's error and the symbolic error model."""

from ._candidates import (
    CANDIDATES,
    MAP_SCALES,
    SERIAL_CANDIDATES,
    SERIAL_MODELS,
    build_model,
    compliant_serial_model,
    offsets_and_registration,
    serial_candidates,
    serial_model,
    structural_free,
)
from ._chain_parameterization import (
    MAP_UNIT,
    ChainDHParameterization,
    ChainParameterization,
    SerialDHParameterization,
    SerialParameterization,
    build_serial_dh_model,
    build_serial_model,
)
from ._compliance import (
    COMPLIANCE_NAMES,
    COMPLIANCE_PRIOR,
    COMPLIANCE_UNIT,
    MIN_TORQUE_SPAN_NM,
    CompliantModel,
    split_payload,
    with_payload,
)
from ._description import frame_notes, model_from_description
from ._dh_parameterization import KINDS_OF_MODEL, Parameterization
from ._drift import DRIFT_OPTIONS, DRIFT_VARIABLES, DriftModel, drift_column
from ._errormodel import (
    SymbolicModel,
    first_order_check,
    linearisation_check,
    measured_points_by_pinocchio,
)
from ._families import CHAIN_FAMILY, DH_FAMILY, ModelFamily, model_family
from ._harmonic import HARMONIC_PRIOR, HarmonicModel
from ._orientation import WithOrientation
from ._parameterization import (
    ERROR_AXES,
    FRAME_SIGMA,
    TOOL_POINT_SIGMA_M,
    BaseParameterization,
    kabsch,
    registration_names,
    start_frame,
)
from ._protocol import MEMBERS, AtPoses, FitModel, KinematicModel, WithInputs, WithPrior
from ._subset import SubsetParameterization, frame_and_tool_only

__all__ = [
    "DRIFT_OPTIONS",
    "DRIFT_VARIABLES",
    "DriftModel",
    "drift_column",
    "CHAIN_FAMILY",
    "DH_FAMILY",
    "ModelFamily",
    "model_family",
    "HARMONIC_PRIOR",
    "HarmonicModel",
    "AtPoses",
    "BaseParameterization",
    "ChainDHParameterization",
    "ChainParameterization",
    "CANDIDATES",
    "COMPLIANCE_NAMES",
    "COMPLIANCE_PRIOR",
    "MIN_TORQUE_SPAN_NM",
    "COMPLIANCE_UNIT",
    "CompliantModel",
    "ERROR_AXES",
    "FRAME_SIGMA",
    "KINDS_OF_MODEL",
    "FitModel",
    "KinematicModel",
    "WithInputs",
    "WithPrior",
    "MAP_SCALES",
    "MAP_UNIT",
    "MEMBERS",
    "Parameterization",
    "SERIAL_CANDIDATES",
    "compliant_serial_model",
    "serial_candidates",
    "SERIAL_MODELS",
    "SerialDHParameterization",
    "SerialParameterization",
    "SubsetParameterization",
    "SymbolicModel",
    "TOOL_POINT_SIGMA_M",
    "WithOrientation",
    "build_model",
    "build_serial_dh_model",
    "build_serial_model",
    "first_order_check",
    "frame_and_tool_only",
    "frame_notes",
    "kabsch",
    "linearisation_check",
    "measured_points_by_pinocchio",
    "model_from_description",
    "offsets_and_registration",
    "registration_names",
    "start_frame",
    "serial_model",
    "structural_free",
    "split_payload",
    "with_payload",
]
