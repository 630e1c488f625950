"""What a calibration returns: :class:`CalibrationResult`, the fit and its quality figures."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from study.models import KinematicModel

from ._ga import GAResult
from ._identifiability import IdentifiabilityReport
from ._settings import CalibrationSettings


@dataclass
class CalibrationResult:
    """A calibration and its quality figures.

    Attributes:
        model: the model fitted (a :class:`study.models.KinematicModel`).
        x: shape (n,), the identified parameters (SI units).
        std: shape (n,), their standard deviations from the fit covariance (NaN if fixed).
        identified: shape (n,) bool, whether the data could identify each one.
        identifiability: the report on the training rows.
        residuals: ``{"train": {"before": .., "after": ..}, "holdout": {...}}`` in mm
            (each an :func:`study.calibration.error_stats_mm` dict).
        noise_mm: the per-axis noise sigma estimated from the final residuals, mm.
        outlier_rows: file line numbers of the rows flagged as outliers.
        ga: the GA's result (or None).
        lm: a dict about the least-squares stage (or None).
        train_index, holdout_index: row indices into the measurements.
        settings: what was asked.
        timing_s: wall seconds of the stages (``identifiability_s``, ``ga_s``, ``lm_s``).
        covariance: shape (n, n), the parameters' covariance (SI units; zero for those not
            fitted), from the SVD of the column-scaled Jacobian; None without least squares.
    """

    model: KinematicModel
    x: np.ndarray
    std: np.ndarray
    identified: np.ndarray
    identifiability: IdentifiabilityReport
    residuals: dict[str, dict[str, Any]]
    noise_mm: float
    outlier_rows: list[int]
    ga: GAResult | None
    lm: dict[str, Any] | None
    train_index: np.ndarray
    holdout_index: np.ndarray
    settings: CalibrationSettings
    timing_s: dict[str, float] = field(default_factory=dict)
    covariance: np.ndarray | None = None

    def parameters(self) -> list[dict[str, Any]]:
        """One dict per parameter: name, unit, value, std (None if not finite), identified."""
        model = self.model
        return [
            {
                "name": name,
                "unit": unit,
                "value": float(value),
                "std": None if not math.isfinite(std) else float(std),
                "identified": bool(ok),
            }
            for name, unit, value, std, ok in zip(
                model.names, model.units, self.x, self.std, self.identified, strict=True
            )
        ]
