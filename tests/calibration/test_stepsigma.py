"""σ_new's τ² from one-step folds agrees with refitted folds (``step_cv_residuals``).

A simulated UR5 cell (factory-like truth, 0.05 mm noise per axis), the D-H model with the
frame and the tool point unknown on 50 rows: τ_a² per axis from 5-fold CV residuals has a
relative standard error of √(2/n) over the n held-out residuals of an axis. The one-step
folds' τ² must lie well within that of the refitted folds' (a tenth of it: both read the
same rows, and the model is nearly linear in its small errors), while one-step folds
that keep the fold's rows in the fit (in-sample residuals) fall about two standard
errors low.
"""

from __future__ import annotations

import numpy as np
import pytest

from study import load_robot
from study.calibration import (
    FAST_SETTINGS,
    cv_residuals,
    leftover_variance,
    model_for,
    step_cv_residuals,
)
from study.measurements import Measurements
from study.simulation import default_truth, make_truth

NOISE_M, ROWS, K, SEED = 5e-5, 50, 5, 0
#: |τ²_step − τ²_refit| per axis within this share of τ²_refit's standard error.
SHARE_OF_SE = 0.1


def _factory(robot, measurements):
    return model_for(robot, measurements, "dh", "unknown", "unknown")[0]


@pytest.fixture(scope="module")
def cell():
    robot = load_robot("ur5")
    rng = np.random.default_rng(SEED)
    truth = make_truth(robot, default_truth(robot), rng)
    q = robot.sample_configurations(ROWS, rng)
    points = truth.tool_pose(q, 0.0)[:, :3, 3] + rng.normal(0, NOISE_M, (ROWS, 3))
    data = Measurements.from_arrays(q, points)
    refit = cv_residuals(robot, data, _factory, K, SEED, FAST_SETTINGS)
    tau2 = leftover_variance(refit, np.zeros((ROWS, 3)))
    return robot, data, tau2, tau2 * np.sqrt(2 / ROWS)


def _step_tau2(robot, data) -> np.ndarray:
    step = step_cv_residuals(robot, data, _factory, K, SEED, FAST_SETTINGS)
    assert step["folds"] == "one-step"
    return leftover_variance(step, np.zeros((ROWS, 3)))


def test_one_step_tau2_is_the_refitted_one(cell):
    robot, data, tau2, se = cell
    assert np.all(tau2 > 0)
    assert np.all(np.abs(_step_tau2(robot, data) - tau2) < SHARE_OF_SE * se)


def test_folds_that_keep_their_rows_are_caught(cell, monkeypatch):
    """The breakage: each fold's step from the normal equations of every row."""
    from study.calibration import _fastcv

    monkeypatch.setattr(_fastcv.FullFit, "without", lambda self, fold, normal: normal)
    robot, data, tau2, se = cell
    assert np.all(np.abs(_step_tau2(robot, data) - tau2) > SHARE_OF_SE * se)
