"""A model's capabilities are declared by its type (``study.models.WithInputs``, ``WithPrior``).

The fit reads them through these types: a compliant model's poses carry each row's
payload, a rigid model's are the joint angles; a model declaring a prior gets the MAP fit
only when it has one.
"""

from __future__ import annotations

import numpy as np

from study import load_robot
from study.calibration import model_inputs
from study.measurements import Measurements
from study.models import CompliantModel, Parameterization, WithInputs, WithPrior, serial_candidates


def test_the_poses_a_fit_sees_follow_the_declared_inputs():
    robot = load_robot("ur5")
    rng = np.random.default_rng(2)
    q = robot.sample_configurations(4, rng)
    payload = np.array([0.0, 1.0, 2.0, 0.5])
    rows = Measurements.from_arrays(q, np.zeros((4, 3)), payload_kg=payload)
    rigid = Parameterization(robot, "complete")
    compliant = CompliantModel(rigid)
    assert isinstance(compliant, WithInputs) and not isinstance(rigid, WithInputs)
    np.testing.assert_array_equal(model_inputs(rigid, rows), q)
    np.testing.assert_array_equal(model_inputs(compliant, rows), np.column_stack([q, payload]))


def test_a_declared_prior_is_read_through_its_type():
    tiago = load_robot("tiago")
    rng = np.random.default_rng(3)
    q = tiago.sample_configurations(6, rng)
    rows = Measurements.from_arrays(q, tiago.tool_position(q))
    factories = serial_candidates(tiago)
    prior = factories["complete+map1"](tiago, rows)
    assert isinstance(prior, WithPrior) and prior.map_sigma() is not None
    assert not isinstance(factories["complete"](tiago, rows), WithPrior)  # least squares
    assert not isinstance(Parameterization(load_robot("ur5"), "dh"), WithPrior)


def test_a_harmonic_prior_is_declared_by_its_type_and_passed_through_wrappers():
    from study.calibration import MAP_NOISE_M
    from study.calibration._robust import term_prior_weights
    from study.models import HARMONIC_PRIOR, HarmonicModel, WithTermPrior

    rigid = Parameterization(load_robot("ur5"), "complete")
    harmonic = HarmonicModel(rigid, 2)
    assert isinstance(harmonic, WithTermPrior) and not isinstance(rigid, WithTermPrior)
    assert term_prior_weights(rigid, MAP_NOISE_M) is None
    assert term_prior_weights(CompliantModel(rigid), MAP_NOISE_M) is None  # free terms only
    for model in (harmonic, CompliantModel(harmonic)):
        weights = term_prior_weights(model, MAP_NOISE_M)
        own = np.zeros(model.n, bool)
        own[rigid.n : rigid.n + harmonic.n - rigid.n] = True
        k = np.tile(np.repeat([1, 2], 2), 6)  # cos k, sin k of each joint
        np.testing.assert_allclose(weights[own], MAP_NOISE_M / (HARMONIC_PRIOR / k**2))
        assert not np.any(weights[~own])


def test_what_a_fit_evaluates_is_a_fit_model():
    """The fit stages take a ``FitModel``: every model, and the row-weighted one without a robot."""
    from study.calibration._weights import RowWeighted
    from study.models import FitModel, KinematicModel

    rigid = Parameterization(load_robot("ur5"), "complete")
    weighted = RowWeighted(rigid)
    assert isinstance(rigid, FitModel) and isinstance(weighted, FitModel)
    assert not isinstance(weighted, KinematicModel)  # no robot, frames or description
