"""τ², the leftover of ``sigma_new_mm``, at few rows per parameter (the TIAGo's regime).

A simulated UR5, geometric truth (the nominal arm), 0.05 mm noise per axis, the D-H
model fitted on 12 rows (19 identifiable parameters, 36 coordinates; each 5-fold fit sees
9 or 10 rows): on fresh measured rows E[|e|²/σ_new²] should be 1. The former estimator,
mean(r²) − k/(k−1)·mean(Σ_aa of the full fit), takes the folds' variance for the full
fit's times k/(k−1) and makes σ_new too large; the likelihood with each fold fit's own
variance does not. Both bounds are multiples of the Monte-Carlo standard error of E over
the draws.
"""

from __future__ import annotations

import numpy as np
import pytest

from study import load_robot
from study.calibration import (
    FAST_SETTINGS,
    calibrate_model,
    cv_residuals,
    leftover_variance,
    point_covariance,
    sigma_new_mm,
)
from study.measurements import Measurements
from study.models import Parameterization

NOISE_M = 5e-5
ROWS, FRESH, DRAWS = 12, 300, 64
#: Bounds in Monte-Carlo standard errors of the mean of E over the draws.
SE_BOUND = 3.0


def _ratios(robot, seed: int) -> dict[str, float]:
    """E[|e|²/σ_new²] on fresh rows for each estimator, one simulated cell."""
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(ROWS, rng)
    data = Measurements.from_arrays(q, robot.tool_position(q) + rng.normal(0, NOISE_M, (ROWS, 3)))
    factory = lambda r, m: Parameterization(r, "dh")  # noqa: E731
    result = calibrate_model(robot, data, FAST_SETTINGS, factory(robot, data))
    full = point_covariance(result.model, result.x, result.covariance, q)
    full = np.nan_to_num(np.diagonal(full, axis1=1, axis2=2))
    cv = cv_residuals(robot, data, factory, 5, seed)
    fresh = robot.sample_configurations(FRESH, rng)
    error = robot.tool_position(fresh) + rng.normal(0, NOISE_M, (FRESH, 3))
    error = error - result.model.positions(fresh, result.x)
    model_part = point_covariance(result.model, result.x, result.covariance, fresh)
    out = {}
    for estimator in ("likelihood", "scaled"):
        sigma = sigma_new_mm(model_part, leftover_variance(cv, full, estimator)) * 1e-3
        out[estimator] = float(np.mean(np.sum(error**2, axis=1) / sigma**2))
    return out


@pytest.fixture(scope="module")
def ratios():
    robot = load_robot("ur5")
    draws = [_ratios(robot, seed) for seed in range(DRAWS)]
    return {key: np.array([d[key] for d in draws]) for key in draws[0]}


def _standard_errors_from_one(values: np.ndarray) -> float:
    return abs(float(np.mean(values)) - 1.0) / (float(np.std(values)) / np.sqrt(len(values)))


def test_the_likelihood_leftover_is_honest_at_few_rows(ratios):
    assert _standard_errors_from_one(ratios["likelihood"]) < SE_BOUND


def test_the_former_leftover_is_not(ratios):
    # the former rule's σ_new is too large here: E well below 1 (0.78 ± 0.05)
    assert float(np.mean(ratios["scaled"])) < 1.0
    assert _standard_errors_from_one(ratios["scaled"]) > SE_BOUND


def test_the_likelihood_is_zero_when_the_folds_explain_everything():
    cv = {"k": 5, "residual_m": np.full((10, 3), 1e-5), "fold_variance_m2": np.full((10, 3), 4e-10)}
    assert np.all(leftover_variance(cv, np.zeros((10, 3))) == 0.0)
    cv["fold_variance_m2"] = np.zeros((10, 3))  # then τ² is the residuals' mean square
    assert np.allclose(leftover_variance(cv, np.zeros((10, 3))), 1e-10)


@pytest.mark.parametrize("seed", range(5))
def test_the_likelihood_root_is_scipys(seed):
    """The bisection finds the root SciPy's ``brentq`` finds on the same bracket."""
    from scipy.optimize import brentq

    from study.calibration._newmeasure import TINY_VARIANCE_M2, _likelihood_tau2

    rng = np.random.default_rng(seed)
    own = rng.uniform(0.0, 2e-8, 40)  # the fold fits' own variances, m²
    residual = rng.normal(0.0, np.sqrt(own + 1e-8))  # τ² = 1e-8 m² (0.1 mm)

    def score(tau2: float) -> float:
        total = tau2 + own
        return float(np.sum((residual**2 - total) / np.maximum(total, TINY_VARIANCE_M2) ** 2))

    expected = brentq(score, 0.0, float(np.max(residual**2)), xtol=1e-24)
    assert abs(_likelihood_tau2(residual, own) - expected) <= 1e-9 * expected
