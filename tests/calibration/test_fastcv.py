"""One-step k-fold CV (``study.calibration._fastcv``) against refitted folds, on simulated cells.

A known truth (0.2 mm / 0.2 mrad link errors, 0.02 mm noise per axis): the one-step
folds' CV RMS must match the refitted folds' to a tenth of the noise floor σ·√(p/3n)
(the size of what CV adds to the training RMS, the quantity the rule compares).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from study import load_robot
from study.calibration import FAST_SETTINGS, model_inputs, repeated_kfold
from study.calibration._fastcv import step_cv_row
from study.measurements import Measurements
from study.models import Parameterization, serial_candidates

NOISE_M = 2e-5


def _geometric_cell(robot, factory, n, seed=0):
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(n, rng)
    rows = Measurements.from_arrays(q, np.zeros((n, 3)), source="probe")
    model = factory(robot, rows)
    x = rng.normal(0, 2e-4, model.n)
    points = model.positions(model_inputs(model, rows), x) + rng.normal(0, NOISE_M, (n, 3))
    return Measurements.from_arrays(q, points, source="<geometric truth>")


def _complete(robot, measurements):
    return Parameterization(robot, "complete")


def _serial(name):
    def factory(robot, measurements):
        factories = serial_candidates(robot)
        return factories[name](robot, measurements, measurement_frame="known", tool_point="known")

    return factory


@pytest.mark.parametrize(
    ("robot_name", "name"),
    [("ur5", "complete"), ("z1", "complete+map1"), ("z1", "complete")],
)
def test_one_step_folds_match_refitted_folds(robot_name, name):
    robot = load_robot(robot_name)
    factory = _complete if robot_name == "ur5" else _serial(name)
    n = 60
    data = _geometric_cell(robot, factory, n)
    step = step_cv_row(robot, data, FAST_SETTINGS, factory, name, k=5, seed=3, repeats=2)
    exact = repeated_kfold(robot, data, FAST_SETTINGS, factory, k=5, seed=3, repeats=2)
    floor_mm = NOISE_M * 1e3 * math.sqrt(step["n_fitted"] / (3 * n))
    assert step["failed"] is None and step["cv"] == "one-step"
    assert abs(step["cv_rms_mm"] - exact["rms_mm"]) < 0.1 * floor_mm
    # the folds are out of sample: CV RMS above the training RMS by about the floor
    assert step["cv_rms_mm"] > step["train_rms_mm"] + 0.5 * floor_mm


def test_a_tie_of_fitted_parameters_goes_to_the_smaller_model():
    """A compliance clipped to zero leaves the plain model: same fitted count, same CV."""
    from study.calibration._selection import _select

    def row(name, n_parameters, cv_mm):
        return {"name": name, "n_fitted": 25, "n_parameters": n_parameters,
                "cv_rms_mm": cv_mm, "cv_rms_se_mm": 0.002}  # fmt: skip

    table = [row("complete", 25, 0.041440), row("complete+compliance", 31, 0.041440 - 1e-12)]
    assert _select(table, "one_se_step")["name"] == "complete"
    assert _select(table, "one_se")["name"] == "complete+compliance"  # the old rule: the float


def test_auto_chooses_on_one_step_folds_by_default():
    """``--model auto`` on a UR: one fit a candidate (rows say ``one-step``); refitted on request."""
    from study.calibration import model_for

    robot = load_robot("ur5")
    data = _geometric_cell(robot, _complete, 60)
    _, choice = model_for(robot, data, "auto", seed=3)
    assert choice["rule"] == "one_se_step"
    # dh and complete, then the choice with compliance (the UR5's URDF has inertias),
    # harmonics 2 and 4, and both: every stage on one-step folds
    assert [row.get("cv") for row in choice["table"]] == ["one-step"] * 6
    assert choice["chosen"] == "complete"  # the truth's link errors are complete-model ones
    _, refitted = model_for(robot, data, "auto", seed=3, rule="one_se")
    assert refitted["chosen"] == "complete" and "cv" not in refitted["table"][0]


def test_one_step_folds_carry_the_harmonics_prior():
    """A narrow cell (±0.6 rad about one posture): the harmonics' prior shapes each fold's fit.

    The one-step folds carry Λ = W² of the fit's Tikhonov rows; without it (Λ = 0) their CV
    RMS is 0.17 floors off the refitted folds', with it 0.001.
    """
    from study.models import HarmonicModel

    robot = load_robot("ur5")
    rng = np.random.default_rng(0)
    n = 60
    q = np.array([0.3, -1.2, 1.4, -1.5, -1.5, 0.4]) + rng.uniform(-0.6, 0.6, (n, 6))
    rigid = Parameterization(robot, "complete")
    x = rng.normal(0, 2e-4, rigid.n)
    points = rigid.positions(q, x) + rng.normal(0, NOISE_M, (n, 3))
    data = Measurements.from_arrays(q, points, source="<narrow geometric truth>")

    def factory(robot, measurements):
        return HarmonicModel(Parameterization(robot, "complete"), 2)

    name = "complete+harmonics2"
    step = step_cv_row(robot, data, FAST_SETTINGS, factory, name, k=5, seed=3, repeats=2)
    exact = repeated_kfold(robot, data, FAST_SETTINGS, factory, k=5, seed=3, repeats=2)
    floor_mm = NOISE_M * 1e3 * math.sqrt(step["n_fitted"] / (3 * n))
    assert step["failed"] is None
    assert abs(step["cv_rms_mm"] - exact["rms_mm"]) < 0.05 * floor_mm
