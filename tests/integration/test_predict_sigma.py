"""The σ columns ``study predict`` writes, against J·C·Jᵀ recomputed and a Monte-Carlo of refits.

One simulated cell through the CLI: ``simulate`` 60 training poses of a factory-like UR5
(0.02 mm noise) and 6 noise-free fresh poses, ``calibrate --model complete --method lm
--loss linear``, ``predict`` on the fresh file. Its sigma_mm, sx_mm, sy_mm, sz_mm are
checked two ways:

1. against J·C·Jᵀ with J by central differences of the calibrated model's positions
   and C read from covariance.json (the package's Jacobian and uncertainty code unused);
2. against the spread of the errors at the fresh poses of refits of the same training
   poses with fresh noise, by an F bound fixed by the design alone (below).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import run_cli
from scipy.stats import f as f_distribution

from study.export import load_covariance
from study.kinematics import load_robot
from study.measurements import read_measurements
from study.models import Parameterization
from study.simulation import MeasuringDevice, make_truth

TRUTH = "factory-like:seed=1"
NOISE_MM = 0.02
TRAIN_POSES = 60
#: Refits in the Monte-Carlo.
DRAWS = 200
#: The family-wise false-alarm rate of the Monte-Carlo's two-sided bounds (Bonferroni over
#: every point and column checked).
FAMILY_ALPHA = 1e-3


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    """The folder of the simulated cell: train.csv, fresh.csv, cal/, p.csv."""
    folder = tmp_path_factory.mktemp("predict_sigma")
    for args in (
        ["simulate", "--truth", TRUTH, "--poses", str(TRAIN_POSES), "--seed", "2"]
        + ["--noise-mm", str(NOISE_MM), "--out", "train.csv"],
        ["simulate", "--truth", TRUTH, "--poses", "6", "--seed", "3", "--noise-mm", "0"]
        + ["--out", "fresh.csv"],
        ["calibrate", "--measurements", "train.csv", "--out", "cal", "--model", "complete"]
        + ["--method", "lm", "--loss", "linear", "--holdout", "0", "--cv", "0", "--quiet"],
        ["predict", "--calibration", "cal", "--measurements", "fresh.csv", "--out", "p.csv"],
    ):
        run_cli(args, folder, check=True)
    return folder


@pytest.fixture(scope="module")
def robot():
    return load_robot("ur5")


@pytest.fixture(scope="module")
def model(robot):
    return Parameterization(robot, "complete")


def _written(cell) -> np.ndarray:
    """p.csv's sigma_mm, sx_mm, sy_mm, sz_mm (N, 4), converted to m."""
    lines = (cell / "p.csv").read_text(encoding="utf-8").splitlines()
    header = lines[0].split(",")
    columns = [header.index(name) for name in ("sigma_mm", "sx_mm", "sy_mm", "sz_mm")]
    rows = [line.split(",") for line in lines[1:]]
    return np.array([[float(row[c]) for c in columns] for row in rows]) * 1e-3


def _fitted(cell, model) -> tuple[np.ndarray, np.ndarray]:
    """parameters.json's values (n,) and which were identified (n,) bool."""
    parameters = json.loads((cell / "cal" / "parameters.json").read_text())["parameters"]
    assert tuple(p["name"] for p in parameters) == model.names
    return (
        np.array([p["value"] for p in parameters], float),
        np.array([p["identified"] for p in parameters], bool),
    )


def _central_jacobian(model, q: np.ndarray, x: np.ndarray, step: float = 1e-7) -> np.ndarray:
    """∂P/∂x (N, 3, n) by central differences of ``model.positions``."""
    columns = []
    for i in range(model.n):
        dx = np.zeros(model.n)
        dx[i] = step
        columns.append((model.positions(q, x + dx) - model.positions(q, x - dx)) / (2 * step))
    return np.stack(columns, axis=-1)


def test_written_sigma_is_j_c_jt(cell, robot, model):
    """Each row's σ = √trace(J·C·Jᵀ) and σ_k = √(J·C·Jᵀ)_kk, J by central differences."""
    x, _ = _fitted(cell, model)
    covariance = load_covariance(cell / "cal", model.names)
    assert covariance is not None
    q = read_measurements(cell / "fresh.csv", robot=robot).q
    jacobian = _central_jacobian(model, q, x)
    point = jacobian @ covariance @ np.swapaxes(jacobian, 1, 2)
    variances = np.diagonal(point, axis1=1, axis2=2)
    expected = np.column_stack([np.sqrt(variances.sum(axis=1)), np.sqrt(variances)])
    # central differences of step h: relative error ~ h²·P'''/P' ~ 1e-12, plus rounding
    # ~ ε·|P|/h ~ 1e-9 of a column: far below the 1e-6 asked
    assert np.allclose(_written(cell), expected, rtol=1e-6, atol=0.0)


def _refit(model, q, positions, identified, x0) -> np.ndarray:
    """Least squares on the identified parameters from x0, by Gauss-Newton to convergence."""
    x = x0.copy()
    for _ in range(20):
        residual = (model.positions(q, x) - positions).ravel()
        jacobian = model.jacobians(q, x)[:, :3, identified].reshape(residual.size, -1)
        step = np.linalg.lstsq(jacobian, -residual, rcond=None)[0]
        x[identified] += step
        if np.max(np.abs(step)) < 1e-13:
            return x
    raise AssertionError("the Gauss-Newton refit did not converge in 20 steps")


def test_written_sigma_matches_refits_with_fresh_noise(cell, robot, model):
    """The mean squared error over refits at each fresh pose, over the written σ², is F(M, ν).

    To first order the fit is linear in the noise: each refit's error at a pose along an
    axis is N(0, σ_n²·v) (v the pose's (J(JᵀJ)⁻¹Jᵀ)_kk), so its mean square over M
    independent refits is σ_n²·v·χ²_M/M. The written σ_k² is s²·v, s² the training fit's
    dof-corrected noise, σ_n²·χ²_ν/ν with ν = 3N − p, independent of the refits' noise. The
    ratio is F(M, ν), whatever σ_n and v: its bounds are fixed by M, N, p and the family
    α alone. For the 3-D σ (sigma_mm) the numerator is a weighted sum of the three axes',
    less spread than one axis's: the same bounds hold, conservatively. Here (M = 200,
    ν = 155, 24 ratios, α = 1e-3) they are 0.54 and 1.89: a σ written × 2 puts the
    ratios near 0.25, × 0.6 near 2.8.
    """
    x, identified = _fitted(cell, model)
    train = read_measurements(cell / "train.csv", robot=robot)
    fresh_q = read_measurements(cell / "fresh.csv", robot=robot).q
    # the refit is the calibration's estimator: on the training rows it finds its x
    again = _refit(model, train.q, train.positions_m, identified, np.zeros(model.n))
    assert np.allclose(again, x, rtol=0, atol=1e-9)
    truth = make_truth(robot, TRUTH, np.random.default_rng(0))  # the spec fixes the draw
    exact = truth.tool_pose(train.q)
    device = MeasuringDevice(noise_m=NOISE_MM * 1e-3)
    errors = []
    for draw in range(DRAWS):
        positions, _, _ = device.measure(exact, np.random.default_rng([24, draw]))
        fitted = _refit(model, train.q, positions, identified, x)
        errors.append(model.positions(fresh_q, fitted) - truth.tool_position(fresh_q))
    squared = np.array(errors) ** 2  # (M, poses, 3)
    mean_square = np.column_stack([squared.sum(axis=2).mean(axis=0), squared.mean(axis=0)])
    ratio = mean_square / _written(cell) ** 2  # (poses, 4)
    dof = 3 * TRAIN_POSES - int(identified.sum())
    tail = FAMILY_ALPHA / (2 * ratio.size)
    low, high = f_distribution.ppf([tail, 1 - tail], DRAWS, dof)
    assert np.all((ratio > low) & (ratio < high)), (low, high, ratio)
