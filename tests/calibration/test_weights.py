"""Row weights from stated standard deviations: closer to the truth where σ differ, a no-op where equal."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import fresh_rms_mm

from study import load_robot
from study.calibration import CalibrationSettings, calibrate
from study.measurements import Measurements
from study.simulation import make_truth

POSES = 120
PRECISE_MM, COARSE_MM = 0.005, 0.2  # stated per-axis σ of half the rows each
SETTINGS = CalibrationSettings(method="lm", loss="linear", seed=3)


def _rows(std_mm: np.ndarray, seed: int):
    robot = load_robot("ur5")
    truth = make_truth(robot, "offsets", np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 1)
    q = robot.sample_configurations(POSES, rng)
    std_m = std_mm * 1e-3
    measured = truth.tool_position(q) + rng.standard_normal((POSES, 3)) * std_m
    return robot, truth, q, measured, std_m


@pytest.mark.parametrize("seed", [1, 2])
def test_weighting_by_stated_sigma_gets_closer_to_the_truth(seed):
    std_mm = np.repeat(np.where(np.arange(POSES) % 2 == 0, PRECISE_MM, COARSE_MM)[:, None], 3, 1)
    robot, truth, q, measured, std_m = _rows(std_mm, seed)
    plain = calibrate(robot, Measurements.from_arrays(q, measured), SETTINGS, progress=False)
    weighted = calibrate(
        robot, Measurements.from_arrays(q, measured, position_std_m=std_m), SETTINGS, progress=False
    )
    p = int(weighted.identified.sum())
    # the noise floor of the fresh-pose error norm, σ·√(p/3n) per axis times √3, with
    # σ the rows' RMS σ (unweighted) or the weighted mean's σ = 1/√mean(1/σ²) (weighted)
    floor_plain = math.sqrt(np.mean(std_mm**2)) * math.sqrt(p / POSES)
    floor_weighted = 1.0 / math.sqrt(np.mean(std_mm**-2.0)) * math.sqrt(p / POSES)
    error_plain, error_weighted = (fresh_rms_mm(robot, truth, r) for r in (plain, weighted))
    assert error_weighted <= 3.0 * floor_weighted, (error_weighted, floor_weighted)
    assert error_plain > 3.0 * floor_weighted, (error_plain, floor_weighted)
    assert error_plain <= 3.0 * floor_plain, (error_plain, floor_plain)
    record = weighted.lm["row_weights"]
    assert record["model_error_mm"] < PRECISE_MM  # no model error in these rows: τ ≈ 0
    # σ of the parameters: the weighted fit's are smaller (it trusts the precise rows)
    fitted = weighted.identified
    assert np.all(weighted.std[fitted] < plain.std[fitted])


def test_equal_stated_sigma_gives_the_unweighted_fit_bit_for_bit():
    std_mm = np.full((POSES, 3), 0.03)
    robot, _, q, measured, std_m = _rows(std_mm, 5)
    plain = calibrate(robot, Measurements.from_arrays(q, measured), SETTINGS, progress=False)
    same = calibrate(
        robot, Measurements.from_arrays(q, measured, position_std_m=std_m), SETTINGS, progress=False
    )
    np.testing.assert_array_equal(same.x, plain.x)
    np.testing.assert_array_equal(same.std, plain.std)
    assert "row_weights" in same.lm and "row_weights" not in plain.lm
