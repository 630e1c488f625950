"""A model's prediction error from one fit on all the training rows: AICc and GCV.

k-fold cross-validation judges a model fitted on (k−1)/k of the rows: on few postures
that is a bias against the larger models, and a posture that alone excites a direction
(leverage near 1) dominates its figure. Two classical estimates use one fit on every
training row instead, with p the fit's effective number of parameters (the number
fitted for least squares on a subset of columns; the trace of the hat matrix under a
Gaussian prior, :func:`study.calibration.map_stage`) and m = 3N the residual
coordinates:

* AICc, Akaike's criterion corrected for small samples (Hurvich and Tsai 1989; for
  linear smoothers Hurvich, Simonoff and Tsai 1998), k = p + 1 with the noise variance::

      AICc = m · log(RSS / m) + 2k + 2k(k + 1) / (m − k − 1)

* GCV, generalised cross-validation (Craven and Wahba 1979), leave-one-out made
  invariant to a rotation of the observations, reported as a norm RMS in mm::

      √(3 · GCV) = √(mean_i |r_i|²) / (1 − p/m)

Both condition on the postures, as the structural selection of
:func:`study.models.structural_free` does (it reads the Jacobian at nominal, never
the measured points), so the selected model's p is its number of columns, with no
hidden selection cost. AICc's correction grows as p nears m, where GCV stays
optimistic (e.g. 25 parameters on 16 postures of the UR10e file).

The choice rule of ``--model auto --model-choice aicc``: among the candidates within 2
of the lowest AICc (Burnham and Anderson's "substantial support"), the one with the
fewest fitted parameters, as the one-SE rule does with a CV figure.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from study.errors import IdentificationError
from study.kinematics import Robot

from ._calibrate import model_inputs
from ._compliant import calibrate_model
from ._result import CalibrationResult
from ._settings import CalibrationSettings
from ._stats import error_stats_mm, rms_standard_error
from ._types import ModelFactory

if TYPE_CHECKING:
    from study.measurements import Measurements

#: Candidates within this much of the lowest AICc are equally supported by the data.
AICC_SUPPORT = 2.0


def effective_parameters(result: CalibrationResult) -> float:
    """The effective number of parameters of a calibration: the MAP fit's trace of the hat matrix, else the number fitted.

    Args:
        result: a :class:`study.calibration.CalibrationResult`.

    Returns:
        The effective number of parameters (0 <= p <= model.n).
    """
    record = result.lm or {}
    if "effective_parameters" in record:
        return float(record["effective_parameters"])
    return float(np.sum(result.identified))


def aicc(residual_m: np.ndarray, p: float) -> float:
    """AICc of a fit of p effective parameters with residuals ``residual_m`` (any shape, m).

    Returns:
        The criterion (lower is better; inf when m <= p + 2: no degree of freedom left).
    """
    m, k = residual_m.size, p + 1.0
    rss = float(np.sum(np.square(residual_m)))
    if m - k - 1 <= 0 or rss <= 0:
        return math.inf
    return m * math.log(rss / m) + 2 * k + 2 * k * (k + 1) / (m - k - 1)


def gcv_rms_mm(residual_m: np.ndarray, p: float) -> tuple[float, float]:
    """√(3 · GCV) in mm, and its standard error, for a fit of p effective parameters.

    √(3 · GCV) is the RMS over rows of g_i = |r_i| / (1 − p/m), r_i (3,) the training
    residual of row i; its standard error is that of an RMS from the spread of g_i², as
    for a k-fold CV figure (:func:`study.calibration.rms_standard_error`).

    Args:
        residual_m: shape (N, 3), the training residuals, m.
        p: the effective number of parameters.

    Returns:
        ``(gcv_rms_mm, se_mm)``; both inf when p >= m = 3N (no degree of freedom left).
    """
    m = residual_m.size
    if p >= m:
        return math.inf, math.inf
    squared = np.sum(residual_m**2, axis=1) / (1.0 - p / m) ** 2
    return rms_standard_error(squared * 1e6)


def information_row(
    robot: Robot,
    measurements: Measurements,
    settings: CalibrationSettings,
    factory: ModelFactory,
    name: str,
) -> dict[str, Any]:
    """One candidate fitted on all of ``measurements`` and judged by AICc and GCV.

    Args:
        robot: a :class:`study.kinematics.Robot`.
        measurements: the training rows.
        settings: calibration settings (``holdout`` is ignored).
        factory: ``(robot, measurements) -> model``.
        name: the candidate's name.

    Returns:
        A dict: ``name``, ``n_parameters``, ``n_fitted``, ``effective_parameters``,
        ``train_rms_mm``, ``aicc``, ``gcv_rms_mm``, ``gcv_rms_se_mm`` and ``failed``
        (the reason, or None; then the figures are infinite).
    """
    model = factory(robot, measurements)
    row: dict[str, Any] = {"name": name, "n_parameters": model.n, "failed": None}
    if model.n == 0:
        x, p, fitted = np.zeros(0), 0.0, 0
    else:
        try:
            whole = replace(settings, holdout=0.0)
            result = calibrate_model(robot, measurements, whole, model)
            model = result.model  # a compliant model's clipped joints are in its result's
        except IdentificationError as error:
            failed = {"n_fitted": 0, "effective_parameters": 0.0, "failed": str(error)}
            figures = ("train_rms_mm", "aicc", "gcv_rms_mm", "gcv_rms_se_mm")
            return row | failed | dict.fromkeys(figures, math.inf)
        x, p, fitted = result.x, effective_parameters(result), int(result.identified.sum())
    residual = model.positions(model_inputs(model, measurements), x) - measurements.positions_m
    gcv, se = gcv_rms_mm(residual, p)
    return row | {
        "n_fitted": fitted,
        "effective_parameters": round(p, 6),
        "train_rms_mm": error_stats_mm(residual)["rms_mm"],
        "aicc": aicc(residual, p),
        "gcv_rms_mm": gcv,
        "gcv_rms_se_mm": se,
    }
