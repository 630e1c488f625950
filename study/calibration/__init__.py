"""Calibration: settings, identifiability, the GA, least squares, the fit, cross-validation."""

from ._auto import AUTO_RULE, HARMONIC_ORDERS, STAGED, keep_residual_map, map_parameters
from ._calibrate import CONDITION_LIMIT, GA_LM_STALL, calibrate, model_inputs
from ._choice import MODEL_CHOICES, SERIAL_CHOICES, SERIAL_RULE, model_for
from ._compliant import MAX_CLIPS, calibrate_compliant, calibrate_model, compliance_summary
from ._crossval import FAST_SETTINGS, fit, kfold_residuals, repeated_kfold
from ._deap import DEAP_RANDOM_MODULES, INVALID_FITNESS
from ._fitness import PAPER_MIN_RELATIVE_COORDINATE
from ._ga import CROSSOVERS, GAResult, GASettings, run_ga
from ._identifiability import (
    COEFFICIENT_TOL,
    RANK_RTOL,
    REFERENCE_POSES,
    TIE_RTOL,
    IdentifiabilityReport,
    analyse,
    check_identifiable,
    effective_sigma,
    pivot_order,
    stacked_jacobian,
)
from ._information import AICC_SUPPORT, aicc, effective_parameters, gcv_rms_mm, information_row
from ._lsq import DAMPING_START, GRAM_RCOND, LOSSES, MESSAGES, LeastSquaresResult, least_squares
from ._map import MAP_NOISE_M, map_stage
from ._newmeasure import (
    cv_residuals,
    cv_summary,
    fitted_residuals,
    leftover_variance,
    sigma_new_mm,
)
from ._options import CALIBRATION_KEYS, GA_KEYS, MODEL_KEYS, calibration_settings_from
from ._register import (
    MIN_ROWS,
    MIN_SPREAD,
    Registration,
    refitted_names,
    register,
    registration_model,
    station_move,
)
from ._residual_map import HYPER_ROWS, MAP_JITTER, ResidualMap, features, fit_residual_map
from ._result import CalibrationResult
from ._robust import MAD_TO_SIGMA, fit_subspace
from ._selection import (
    RULES,
    choice_summary,
    choose_model,
    holdout_check,
    noise_per_axis_mm,
)
from ._settings import FITNESSES, METHODS, CalibrationSettings
from ._split import fold_indices, split_rows
from ._stats import (
    COVARIANCE_RCOND,
    error_stats_mm,
    noise_sigma,
    norm_stats_mm,
    parameter_covariance,
    parameter_std,
    rms_standard_error,
)
from ._uncertainty import (
    CHI2_95_3DOF,
    axis_sigma_mm,
    ellipsoid_axes,
    point_covariance,
    sigma_mm,
    sigma_mm_from_covariance,
)

__all__ = [
    "MIN_ROWS",
    "MIN_SPREAD",
    "Registration",
    "refitted_names",
    "register",
    "registration_model",
    "station_move",
    "HYPER_ROWS",
    "MAP_JITTER",
    "ResidualMap",
    "features",
    "fit_residual_map",
    "cv_residuals",
    "cv_summary",
    "fitted_residuals",
    "leftover_variance",
    "sigma_new_mm",
    "MAP_NOISE_M",
    "SERIAL_CHOICES",
    "SERIAL_RULE",
    "AUTO_RULE",
    "STAGED",
    "HARMONIC_ORDERS",
    "keep_residual_map",
    "map_parameters",
    "CHI2_95_3DOF",
    "axis_sigma_mm",
    "ellipsoid_axes",
    "point_covariance",
    "sigma_mm",
    "sigma_mm_from_covariance",
    "COVARIANCE_RCOND",
    "CALIBRATION_KEYS",
    "GA_KEYS",
    "MODEL_KEYS",
    "calibration_settings_from",
    "COEFFICIENT_TOL",
    "CONDITION_LIMIT",
    "CROSSOVERS",
    "CalibrationResult",
    "CalibrationSettings",
    "DAMPING_START",
    "DEAP_RANDOM_MODULES",
    "FAST_SETTINGS",
    "FITNESSES",
    "GAResult",
    "GASettings",
    "GA_LM_STALL",
    "GRAM_RCOND",
    "INVALID_FITNESS",
    "IdentifiabilityReport",
    "LOSSES",
    "MAX_CLIPS",
    "LeastSquaresResult",
    "MAD_TO_SIGMA",
    "MESSAGES",
    "METHODS",
    "MODEL_CHOICES",
    "PAPER_MIN_RELATIVE_COORDINATE",
    "RANK_RTOL",
    "REFERENCE_POSES",
    "RULES",
    "TIE_RTOL",
    "analyse",
    "calibrate",
    "calibrate_compliant",
    "calibrate_model",
    "check_identifiable",
    "choice_summary",
    "choose_model",
    "compliance_summary",
    "effective_parameters",
    "gcv_rms_mm",
    "information_row",
    "aicc",
    "AICC_SUPPORT",
    "effective_sigma",
    "error_stats_mm",
    "fit",
    "fit_subspace",
    "fold_indices",
    "holdout_check",
    "kfold_residuals",
    "least_squares",
    "map_stage",
    "model_for",
    "model_inputs",
    "noise_per_axis_mm",
    "noise_sigma",
    "norm_stats_mm",
    "parameter_covariance",
    "parameter_std",
    "pivot_order",
    "repeated_kfold",
    "rms_standard_error",
    "run_ga",
    "split_rows",
    "stacked_jacobian",
]
