"""AICc and GCV: one fit per candidate on the training rows, and the choice of --model auto."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.stats
from helpers import data_file, needs_data

from study import load_robot
from study.calibration import (
    AICC_SUPPORT,
    CalibrationSettings,
    aicc,
    calibrate_model,
    choose_model,
    gcv_rms_mm,
    holdout_check,
    model_for,
    model_inputs,
)
from study.measurements import Measurements, read_measurements
from study.simulation import make_truth

SEED = 11
UR10E_FILE = "figaroh_ur10e_calibration.csv"
UR10E_SEED = 1  # FIGAROH's split: held-out rows 1, 7, 12, 16, 20, 21, 22 (tests/test_crossval.py)
UR10E_TARGET_MM = 4.0
TIAGO_TRAINING = "figaroh_tiago_mocap_training_2021-11-30.csv"
TIAGO_VALIDATION = "figaroh_tiago_mocap_validation_2021-11-26.csv"
FIGAROH_FULL_PARAMS_MM = 3.07  # FIGAROH's published validation norm RMSE of full_params
LM = CalibrationSettings(method="lm", loss="linear")


def test_aicc_is_akaikes_corrected_criterion_of_the_gaussian_likelihood():
    rng = np.random.default_rng(SEED)
    residual = rng.normal(0.0, 2e-3, (20, 3))
    m = residual.size
    for p in (0.0, 9.0, 25.5):
        sigma = math.sqrt(np.mean(residual**2))  # the MLE of the noise
        log_likelihood = scipy.stats.norm.logpdf(residual, scale=sigma).sum()
        k = p + 1
        reference = -2 * log_likelihood + 2 * k + 2 * k * (k + 1) / (m - k - 1)
        # aicc drops the constant m·(log 2π + 1), the same for every candidate
        assert aicc(residual, p) + m * (math.log(2 * math.pi) + 1) == pytest.approx(reference)
    assert math.isinf(aicc(residual, m - 2.0))


def test_gcv_is_leave_one_out_when_every_row_weighs_alike():
    # the mean of the points (p = 3): every row's leverage is 1/N, so leaving row i out
    # scales its residual by N/(N-1) = 1/(1 - p/m), which GCV applies to every row
    rng = np.random.default_rng(SEED + 1)
    points = rng.normal(0.0, 1e-3, (15, 3))
    n = len(points)
    loo = [points[i] - np.delete(points, i, axis=0).mean(axis=0) for i in range(n)]
    loo_rms_mm = math.sqrt(np.mean(np.sum(np.square(loo), axis=1))) * 1e3
    gcv, se = gcv_rms_mm(points - points.mean(axis=0), 3.0)
    assert gcv == pytest.approx(loo_rms_mm, rel=1e-12)
    assert 0 < se < gcv


def tracker_rows(robot, truth_model, poses, noise_m, seed):
    """Positions of tool0 on ``truth_model`` in the base frame, with Gaussian noise."""
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(poses, rng)
    points = robot.tool_position(q, model=truth_model)
    return Measurements.from_arrays(q, points + rng.normal(0.0, noise_m, points.shape))


def test_aicc_choice_is_small_when_noise_dominates_and_the_kinematics_when_data_carry_it():
    robot = load_robot("ur5")
    candidates = ["frame+tool", "dh+frame+tool", "complete+frame+tool"]
    truth = make_truth(robot, "offsets", np.random.default_rng(SEED + 2)).model  # 0.5 mm, 0.05°
    noisy = tracker_rows(robot, truth, 16, 2e-3, SEED + 2)
    choice = choose_model(robot, noisy, candidates, rule="aicc")
    assert choice["chosen"] == "frame+tool" and choice["rule"] == "aicc"
    clean = tracker_rows(robot, truth, 40, 2e-5, SEED + 3)
    choice = choose_model(robot, clean, candidates, rule="aicc")
    table = {row["name"]: row for row in choice["table"]}
    best = min(row["aicc"] for row in table.values())
    assert choice["chosen"] == "dh+frame+tool"  # the smaller of the two that reach the noise
    assert table["dh+frame+tool"]["aicc"] <= best + AICC_SUPPORT
    assert table["frame+tool"]["aicc"] > best + AICC_SUPPORT


def test_aicc_choice_on_figaroh_ur10e_split_is_registration_within_target():
    robot = load_robot("ur10e")
    data = read_measurements(
        data_file(UR10E_FILE), mapping="figaroh_ur10e", robot=robot, frame="device"
    )
    check = holdout_check(robot, data, UR10E_SEED, rule="aicc")
    assert check["holdout_rows"] == [1, 7, 12, 16, 20, 21, 22]
    assert check["chosen"] == "frame+tool"
    assert check["holdout_rms_mm"] <= UR10E_TARGET_MM


def _tiago_validation_rms_mm(name: str, rule: str | None = None) -> tuple[float, dict | None]:
    robot = load_robot("tiago")

    def read(file_name):
        return read_measurements(
            data_file(file_name), mapping="figaroh_tiago", robot=robot, frame="device"
        )

    training, validation = read(TIAGO_TRAINING), read(TIAGO_VALIDATION)
    model, choice = model_for(robot, training, name, "unknown", "unknown", rule=rule)
    result = calibrate_model(robot, training, LM, model)
    fitted = result.model
    error = fitted.positions(model_inputs(fitted, validation), result.x) - validation.positions_m
    return math.sqrt(np.mean(np.sum(error**2, axis=1))) * 1e3, choice


@needs_data(TIAGO_TRAINING, TIAGO_VALIDATION)
def test_figaroh_full_params_selection_reproduces_its_validation_figure():
    rms_mm, _ = _tiago_validation_rms_mm("complete")
    assert rms_mm == pytest.approx(FIGAROH_FULL_PARAMS_MM, abs=0.01)


@needs_data(TIAGO_TRAINING, TIAGO_VALIDATION)
def test_aicc_on_the_tiago_training_rows_chooses_a_compliant_model_that_beats_figaroh():
    """AICc, the serial arms' former default (chosen after consulting this validation file)."""
    rms_mm, choice = _tiago_validation_rms_mm("auto", rule="aicc")
    assert choice["rule"] == "aicc"
    assert choice["chosen"].endswith("+compliance")
    assert {row["name"] for row in choice["table"]} >= {"offsets", "complete", "complete+map1"}
    assert rms_mm <= FIGAROH_FULL_PARAMS_MM  # 2.83 mm: the joints twist under the arm's weight
