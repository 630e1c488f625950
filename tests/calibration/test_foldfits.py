"""One set of fold fits per calibration: the report's cross-validation and σ_new's folds.

``study calibrate`` reports a k-fold ``cross_validation`` (``--cv``) and estimates τ², the
leftover of σ_new, from k-fold residuals too; with the same k and seed these are the same
k fits (FAST_SETTINGS, the same rows and factory), so they are fitted once
(:func:`study.calibration.fold_fits`) and both sections read them.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import simulate

from study import load_robot
from study.calibration import (
    FAST_SETTINGS,
    _crossval,
    _newmeasure,
    cv_residuals,
    fold_fits,
    fold_indices,
    kfold_residuals,
)
from study.calibration import fit as calibration_fit
from study.cli import build_parser
from study.cli._calfit import fit
from study.cli._calibrate import settings_from_args
from study.cli._newmeasure import leftover_fit
from study.models import CANDIDATES

ROWS, K, SEED = 30, 5, 3


@pytest.fixture(scope="module")
def cell():
    robot = load_robot("ur5")
    data, _, _ = simulate(robot, "offsets", poses=ROWS, noise_m=5e-5, seed=SEED)
    return robot, data


def test_shared_folds_give_the_separate_figures(cell):
    robot, data = cell
    factory = CANDIDATES["dh+frame+tool"]
    fits = fold_fits(robot, data, FAST_SETTINGS, factory, K, SEED)
    alone = kfold_residuals(robot, data, FAST_SETTINGS, factory, K, SEED)
    shared = kfold_residuals(robot, data, FAST_SETTINGS, factory, K, SEED, fits)
    assert shared == alone  # every figure, the per-row errors included, to the bit
    assert shared["errors_mm"] == _refitted_errors_mm(robot, data, factory)
    cv_alone = cv_residuals(robot, data, factory, K, SEED)
    cv_shared = cv_residuals(robot, data, factory, K, SEED, fits=fits)
    assert cv_alone.keys() == cv_shared.keys()
    for key, value in cv_alone.items():
        assert np.array_equal(value, cv_shared[key]), key


def _refitted_errors_mm(robot, data, factory) -> list[float]:
    """The held-out |error| per row, mm, each fold refitted here by :func:`fit` (the reference)."""
    errors = np.zeros(len(data))
    for fold in fold_indices(len(data), K, SEED):
        training = data.subset(np.setdiff1d(np.arange(len(data)), fold))
        model = factory(robot, training)
        x, _, _ = calibration_fit(robot, training, FAST_SETTINGS, model)
        predicted = model.positions(data.q[fold], x)
        errors[fold] = np.linalg.norm(predicted - data.positions_m[fold], axis=1) * 1e3
    return errors.tolist()


def _count_fold_fits(monkeypatch, rows: int) -> list[int]:
    """Patch the fold machinery's calibrate_model: the row counts of the fits under ``rows``."""
    counted: list[int] = []
    for module in (_crossval, _newmeasure):
        original = module.calibrate_model

        def counting(robot, measurements, *args, _original=original, **kwargs):
            if len(measurements) < rows:  # a fold's fit, not the calibration itself
                counted.append(len(measurements))
            return _original(robot, measurements, *args, **kwargs)

        monkeypatch.setattr(module, "calibrate_model", counting)
    return counted


def test_a_calibration_fits_its_folds_once(cell, monkeypatch, tmp_path):
    robot, data = cell
    words = ["calibrate", "--measurements", "m.csv", "--out", str(tmp_path / "cal")]
    args = build_parser().parse_args([*words, "--method", "lm", "--quiet", "--seed", "1"])
    args.model = "dh"  # what _calibrate.run sets for no --model
    counted = _count_fold_fits(monkeypatch, ROWS)
    result, extra, factory = fit(args, robot, data, settings_from_args(args))
    extra.update(leftover_fit(args, robot, data, result, factory).sections)
    assert extra["cross_validation"]["k"] == K and "new_measurement" in extra
    assert len(counted) == K, counted  # not 2K: both sections from one set of folds


def test_above_the_step_rows_sigma_new_fits_no_fold(cell, monkeypatch, tmp_path):
    """Above ``STEP_SIGMA_ROWS`` training rows (lowered here) σ_new's folds are one-step."""
    import study.calibration

    robot, data = cell
    words = ["calibrate", "--measurements", "m.csv", "--out", str(tmp_path / "cal")]
    args = build_parser().parse_args([*words, "--method", "lm", "--quiet", "--cv", "0"])
    args.model = "dh"
    monkeypatch.setattr(study.calibration, "STEP_SIGMA_ROWS", ROWS - 1)
    counted = _count_fold_fits(monkeypatch, ROWS)
    result, _, factory = fit(args, robot, data, settings_from_args(args))
    sections = leftover_fit(args, robot, data, result, factory).sections
    assert sections["new_measurement"]["cross_validation"]["folds"] == "one-step"
    assert "cross_validation" not in sections and counted == []


def test_sigma_new_steps_from_the_choice_s_own_fit(cell, monkeypatch, tmp_path):
    """``--model auto`` fits each candidate once; σ_new's one-step folds reuse the chosen's fit."""
    import study.calibration
    from study.calibration import _fastcv

    robot, data = cell
    words = ["calibrate", "--measurements", "m.csv", "--out", str(tmp_path / "cal")]
    args = build_parser().parse_args([*words, "--method", "lm", "--quiet", "--cv", "0"])
    args.model, args.measurement_frame, args.tool_point = "auto", "unknown", "unknown"
    monkeypatch.setattr(study.calibration, "STEP_SIGMA_ROWS", ROWS - 1)
    whole: list[int] = []
    original = _fastcv.calibrate_model

    def counting(robot, measurements, *args, **kwargs):
        whole.append(len(measurements))
        return original(robot, measurements, *args, **kwargs)

    monkeypatch.setattr(_fastcv, "calibrate_model", counting)
    _fastcv._FITS.clear()
    result, extra, factory = fit(args, robot, data, settings_from_args(args))
    leftover_fit(args, robot, data, result, factory)
    fitted = [row for row in extra["model_choice"]["table"] if row["n_parameters"]]
    assert len(whole) == len(fitted)  # one fit a candidate (nominal: none), no more


def test_the_one_step_choice_reads_its_chosen_fit(cell, monkeypatch):
    """``choose_model`` under the one-step rule fits the chosen candidate once, not twice.

    Its one fit (the choice table's) is the chosen model's fit on every row; the result is
    the same x as a separate refit, to the bit (the rows state no σ).
    """
    from study.calibration import _crossval, _fastcv, choose_model

    robot, data = cell
    _fastcv._FITS.clear()
    refits: list[int] = []
    original = _crossval.calibrate_model

    def counting(robot, measurements, *args, **kwargs):
        refits.append(len(measurements))
        return original(robot, measurements, *args, **kwargs)

    monkeypatch.setattr(_crossval, "calibrate_model", counting)
    names = ["frame+tool", "dh+frame+tool"]
    choice = choose_model(robot, data, names, FAST_SETTINGS, K, SEED, rule="one_se_step")
    assert refits == []  # the chosen candidate's fit read from the choice table's
    x, fitted, rms = calibration_fit(robot, data, FAST_SETTINGS, choice["factory"](robot, data))
    assert np.array_equal(choice["x"], x)
    assert (choice["n_fitted"], choice["train_rms_mm"]) == (fitted, rms)
