"""The drift with temperature or time (:class:`study.models.DriftModel`): its Jacobian, its
description, and a known thermal expansion and velocity recovered on simulated rows."""

from __future__ import annotations

import numpy as np
import pytest

from study import load_robot
from study.calibration import (
    FAST_SETTINGS,
    calibrate_model,
    choose_model,
    drift_candidates,
    holdout_check,
)
from study.measurements import Measurements
from study.models import DriftModel, Parameterization, build_model, model_from_description

NOISE_M = 2e-5
#: The true thermal expansion (aluminium, 1/K) and velocity (m/s: 0.18 mm/h).
ALPHA = 2.3e-5
VELOCITY = np.array([5e-8, -3e-8, 2e-8])


@pytest.fixture(scope="module")
def robot():
    return load_robot("ur5")


def rows(robot, model, x, n, seed, variable, values):
    """Simulated measurements of ``model`` at ``x`` (0.02 mm noise), with the variable's column."""
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(n, rng)
    column = values(rng, n)
    points = model.positions(model.with_column(q, column), x) + rng.normal(0, NOISE_M, (n, 3))
    return Measurements.from_arrays(q, points, **{variable: column})


@pytest.mark.parametrize("variable", ["temperature_c", "time_s"])
def test_jacobian_matches_finite_differences(robot, variable):
    rng = np.random.default_rng(0)
    q = robot.sample_configurations(6, rng)
    base = build_model(robot, Measurements.from_arrays(q, robot.tool_position(q)), "complete",
                       "unknown", "unknown")  # fmt: skip
    model = DriftModel(base, variable, 20.0)
    x = rng.normal(0, 1e-3, model.n)
    x[base.n :] = 3e-4 if variable == "temperature_c" else 1e-3  # large: the cross terms show
    poses = model.with_column(q, rng.uniform(0, 40, len(q)))
    jacobian = model.jacobians(poses, x)
    numeric = np.zeros_like(jacobian)
    for i in range(model.n):
        step = np.zeros(model.n)
        step[i] = 1e-7
        numeric[:, :, i] = (
            model.positions(poses, x + step) - model.positions(poses, x - step)
        ) / 2e-7
    # central differences of a smooth map: error O(h²·P''') ~ 1e-12, far below this
    assert np.max(np.abs(jacobian - numeric)) < 1e-6


def test_description_rebuilds_the_model(robot):
    model = DriftModel(Parameterization(robot, "complete"), "temperature_c", 23.5)
    again = model_from_description(robot, model.describe())
    assert isinstance(again, DriftModel) and again.names == model.names
    assert again.reference == 23.5
    q = robot.sample_configurations(4, np.random.default_rng(1))
    x = np.r_[np.zeros(model.base.n), ALPHA]
    poses = model.with_column(q, [10.0, 20.0, 30.0, 40.0])
    assert np.allclose(again.positions(poses, x), model.positions(poses, x), atol=1e-12)


def _floor(model, data, x, index):
    """The parameters' std if nothing else were fitted: σ / ‖its Jacobian column‖ (noise floor)."""
    from study.calibration import model_inputs

    columns = model.jacobians(model_inputs(model, data), x)[:, :3, index]
    return NOISE_M / np.linalg.norm(columns.reshape(-1, len(index)), axis=0)


def test_known_thermal_expansion_is_recovered(robot):
    truth = DriftModel(Parameterization(robot, "dh"), "temperature_c", 25.0)
    x = np.r_[np.zeros(truth.base.n), ALPHA]
    data = rows(robot, truth, x, 80, 3, "temperature_c", lambda rng, n: rng.uniform(15, 35, n))
    fit = DriftModel.on_rows(Parameterization(robot, "dh"), "temperature_c", data)
    result = calibrate_model(robot, data, FAST_SETTINGS, fit)
    floor = _floor(result.model, data, result.x, [fit.n - 1])[0]
    std = result.std[-1]
    assert std < 3 * floor  # the geometry hardly correlates with a uniform scale
    assert abs(result.x[-1] - ALPHA) < 4 * std


def test_known_velocity_is_recovered(robot):
    truth = DriftModel(Parameterization(robot, "dh"), "time_s", 0.0)
    x = np.r_[np.zeros(truth.base.n), VELOCITY]
    data = rows(robot, truth, x, 80, 4, "time_s", lambda rng, n: np.sort(rng.uniform(0, 7200, n)))
    # the device's frame fitted: a drift about another origin time is a constant offset too
    fit = DriftModel.on_rows(build_model(robot, data, "dh", "unknown"), "time_s", data)
    result = calibrate_model(robot, data, FAST_SETTINGS, fit)
    index = list(range(fit.n - 3, fit.n))
    floor = _floor(result.model, data, result.x, index)
    std = result.std[index]
    assert np.all(std < 3 * floor)
    assert np.all(np.abs(result.x[index] - VELOCITY) < 4 * std)


@pytest.mark.parametrize("alpha, chosen", [(0.0, "dh"), (ALPHA, "dh+drift_temperature")])
def test_the_rule_takes_the_drift_only_where_the_data_carry_it(robot, alpha, chosen):
    truth = DriftModel(Parameterization(robot, "dh"), "temperature_c", 25.0)
    x = np.r_[np.zeros(truth.base.n), alpha]
    data = rows(robot, truth, x, 60, 5, "temperature_c", lambda rng, n: rng.uniform(15, 35, n))
    candidates = {"dh": lambda r, m: Parameterization(r, "dh")}
    candidates |= drift_candidates("dh", candidates, data)
    assert set(candidates) == {"dh", "dh+drift_temperature"}
    assert choose_model(robot, data, candidates, seed=1)["chosen"] == chosen


def test_no_drift_candidate_without_the_column(robot):
    q = robot.sample_configurations(10, np.random.default_rng(0))
    data = Measurements.from_arrays(q, robot.tool_position(q))
    assert drift_candidates("dh", {"dh": None}, data) == {}


def test_a_drift_over_a_prior_is_fitted_with_its_column(robot):
    """The MAP fit (a base with ``map_sigma``) sees the poses the drift model takes.

    It once got the bare joint angles: the drift model read joint 6 as the temperature.
    """
    from study.models import SerialParameterization

    prior = SerialParameterization(robot, map_scale=1.0)
    truth = DriftModel(prior, "temperature_c", 25.0)
    x = np.r_[np.zeros(prior.n), ALPHA]
    data = rows(robot, truth, x, 80, 6, "temperature_c", lambda rng, n: rng.uniform(15, 35, n))
    fit = DriftModel.on_rows(prior, "temperature_c", data)
    assert fit.map_sigma() is not None  # the MAP path
    result = calibrate_model(robot, data, FAST_SETTINGS, fit)
    assert result.lm is not None and result.lm["loss"] == "map"
    # the truth is in the model: the residual noise is the simulated noise, not the drift's
    # 0.1 mm (alpha 2.3e-5/K over 10 K at 0.5 m)
    assert result.noise_mm < 1.5 * NOISE_M * 1e3
    # the prior (sigma 5e-5/K against 1 mm per axis) shrinks alpha toward zero: not by half
    assert 0.5 * ALPHA < result.x[-1] < ALPHA + 4 * result.std[-1]


def test_the_holdout_check_judges_a_drift_at_its_column(robot):
    """``holdout_check`` predicts the held-out rows at the poses the model takes.

    It once passed the bare joint angles: the drift model read joint 6 as the temperature.
    """
    truth = DriftModel(Parameterization(robot, "dh"), "temperature_c", 25.0)
    x = np.r_[np.zeros(truth.base.n), ALPHA]
    data = rows(robot, truth, x, 60, 5, "temperature_c", lambda rng, n: rng.uniform(15, 35, n))
    candidates = {"dh": lambda r, m: Parameterization(r, "dh")}
    candidates |= drift_candidates("dh", candidates, data)
    check = holdout_check(robot, data, seed=1, candidates=candidates)
    noise_mm = np.sqrt(3) * NOISE_M * 1e3  # the RMS length of a row's noise
    # the truth is in the drift model: its held-out error is the noise (a few % above, for
    # the fitted parameters); without the drift, the 0.1 mm expansion stays in it
    assert check["candidates"]["dh+drift_temperature"]["holdout_rms_mm"] < 1.5 * noise_mm
    assert check["candidates"]["dh"]["holdout_rms_mm"] > 2.0 * noise_mm
