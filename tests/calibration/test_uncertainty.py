"""Predicted uncertainty: J·C·Jᵀ, its files, the commands that print it, and its calibration."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from helpers import run_cli
from scipy.stats import chi2

from study.calibration import (
    CHI2_95_3DOF,
    CalibrationSettings,
    calibrate,
    ellipsoid_axes,
    point_covariance,
    sigma_mm,
)
from study.export import load_covariance
from study.kinematics import load_robot, sample_feasible
from study.measurements import Measurements
from study.models import Parameterization
from study.simulation import MeasuringDevice, make_truth

NOISE_M = 2e-5


@pytest.fixture(scope="module")
def robot():
    return load_robot("ur5")


@pytest.fixture(scope="module")
def model(robot):
    return Parameterization(robot, "complete")


def test_chi2_constant():
    assert pytest.approx(chi2.ppf(0.95, 3), rel=1e-12) == CHI2_95_3DOF


def test_point_covariance_against_finite_differences(robot, model):
    """J·C·Jᵀ with J by central differences of the model's positions (not its Jacobian)."""
    rng = np.random.default_rng(0)
    x = rng.normal(0, 1e-4, model.n)
    root = rng.normal(0, 1e-5, (model.n, model.n))
    covariance = root @ root.T
    q = sample_feasible(robot, 4, rng)
    step = 1e-7
    columns = []
    for i in range(model.n):
        dx = np.zeros(model.n)
        dx[i] = step
        columns.append((model.positions(q, x + dx) - model.positions(q, x - dx)) / (2 * step))
    jacobian = np.stack(columns, axis=-1)  # (N, 3, n)
    expected = jacobian @ covariance @ np.swapaxes(jacobian, 1, 2)
    got = point_covariance(model, x, covariance, q)
    assert np.allclose(got, expected, rtol=1e-5, atol=1e-6 * np.abs(expected).max())
    trace = np.trace(expected, axis1=1, axis2=2)
    assert np.allclose(sigma_mm(model, x, covariance, q), np.sqrt(trace) * 1e3, rtol=1e-5)


def test_ellipsoid_surface_is_the_95_percent_contour():
    rng = np.random.default_rng(1)
    root = rng.normal(size=(2, 3, 3))
    covariance = root @ np.swapaxes(root, 1, 2)
    radii, axes = ellipsoid_axes(covariance)
    for c, r, a in zip(covariance, radii, axes, strict=True):
        tips = (a * r).T  # each semi-axis's end point, (3, 3)
        d2 = np.einsum("ni,ij,nj->n", tips, np.linalg.inv(c), tips)
        assert np.allclose(d2, CHI2_95_3DOF)


def _calibrated(robot, model, truth, q, seed):
    positions, _, _ = MeasuringDevice(noise_m=NOISE_M).measure(
        truth.tool_pose(q), np.random.default_rng(seed)
    )
    settings = CalibrationSettings(method="lm", loss="linear")
    return calibrate(robot, Measurements.from_arrays(q, positions), settings, model, False)


def test_predicted_sigma_is_calibrated(robot, model):
    """E[|e|²/σ²] over held-out feasible poses and 12 noise seeds is about 1.

    Per seed the mean ratio spreads with a relative sd of about 0.35 (the bench: 5-95%
    0.47-1.57 at 50 poses), so the mean of 12 has an sd of about 0.1: the bounds are
    4 of those either side of 1.
    """
    truth = make_truth(robot, "factory-like:seed=1", np.random.default_rng(0))
    held = sample_feasible(robot, 200, np.random.default_rng(99))
    ratios = []
    for seed in range(12):
        q = sample_feasible(robot, 50, np.random.default_rng([7, seed]))
        result = _calibrated(robot, model, truth, q, 1000 + seed)
        error = model.positions(held, result.x) - truth.tool_position(held)
        sigma = sigma_mm(model, result.x, result.covariance, held) * 1e-3
        ratios.append(np.mean(np.sum(error**2, axis=1) / sigma**2))
    assert 0.6 < np.mean(ratios) < 1.4, ratios


@pytest.fixture(scope="module")
def calibration(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cal")
    for args in (
        ["simulate", "--poses", "40", "--seed", "2", "--out", "train.csv"],
        ["simulate", "--poses", "8", "--seed", "3", "--noise-mm", "0", "--out", "fresh.csv"],
        ["calibrate", "--measurements", "train.csv", "--out", "cal", "--model", "complete"]
        + ["--method", "lm", "--loss", "linear", "--quiet"],
    ):
        run_cli(args, folder, check=True)
    return folder


def test_folder_keeps_the_covariance(calibration, robot, model):
    data = json.loads((calibration / "cal" / "covariance.json").read_text())
    parameters = json.loads((calibration / "cal" / "parameters.json").read_text())["parameters"]
    assert data["parameters"] == [p["name"] for p in parameters]
    covariance = load_covariance(calibration / "cal", model.names)
    assert np.allclose(covariance, covariance.T)
    std = np.sqrt(np.clip(np.diag(covariance), 0, None))
    for p, s in zip(parameters, std, strict=True):  # the std of parameters.json is its root
        assert (p["std"] is None and s == 0) or p["std"] == pytest.approx(s, rel=1e-9, abs=1e-15)


def test_predict_writes_sigma_and_old_folders_still_load(calibration, tmp_path):
    run_cli(
        ["predict", "--calibration", str(calibration / "cal"), "--measurements"]
        + [str(calibration / "fresh.csv"), "--out", "p.csv"],
        tmp_path,
        check=True,
    )
    lines = (tmp_path / "p.csv").read_text().splitlines()
    header = "line,x,y,z,error_mm,sigma_mm,sx_mm,sy_mm,sz_mm,sigma_new_mm,posture_group"
    assert lines[0] == header
    values = np.array([[float(v) for v in line.split(",")[:-1]] for line in lines[1:]])
    sigma, axes, new = values[:, 5], values[:, 6:9], values[:, 9]
    assert np.all(sigma > 0) and np.allclose(sigma**2, np.sum(axes**2, axis=1))
    assert np.all(new > sigma)  # a new measurement adds what the fit leaves
    old = tmp_path / "old"
    shutil.copytree(calibration / "cal", old)
    (old / "covariance.json").unlink()
    (old / "training_postures.csv").unlink()
    done = run_cli(
        ["predict", "--calibration", "old", "--measurements", str(calibration / "fresh.csv")]
        + ["--out", "q.csv"],
        tmp_path,
        check=True,
    )
    assert (tmp_path / "q.csv").read_text().splitlines()[0] == "line,x,y,z,error_mm"
    assert done.stdout.count("note:") == 1 and "covariance.json" in done.stdout


def test_compensate_prints_sigma(calibration, tmp_path):
    done = run_cli(
        ["compensate", "--calibration", str(calibration / "cal"), "--target", "515.5,0,132.5"]
        + ["--units", "mm"],
        tmp_path,
        check=True,
    )
    answer = json.loads(done.stdout)
    assert 0 < answer["predicted_sigma_mm"] < 1
    assert answer["predicted_sigma_mm"] == pytest.approx(
        np.linalg.norm(answer["predicted_sigma_axes_mm"])
    )


def test_malformed_covariance_is_one_error(calibration, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(calibration / "cal", bad)
    (bad / "covariance.json").write_text('{"parameters": ["x"], "covariance": [[1]]}')
    done = run_cli(
        ["predict", "--calibration", "bad", "--measurements", str(calibration / "fresh.csv")]
        + ["--out", "p.csv"],
        tmp_path,
    )
    assert done.returncode == 2 and "covariance.json" in done.stderr
    assert not (tmp_path / "p.csv").exists()
