"""Poses for compliance: the planner with a CompliantModel, candidates carrying payloads.

The criterion is the predicted error at A and B carrying the task's 5 kg. Candidates that
may carry 5 kg must buy a lower predicted error there than candidates carrying none (whose
compliance columns come from the arm's own weight only, so the 5 kg deflection is an
extrapolation), and the GA's set must beat random sets of the same candidates.
"""

from __future__ import annotations

import numpy as np
import pytest

from study.errors import ConfigError
from study.kinematics import load_robot
from study.models import CompliantModel, Parameterization
from study.planning import GASettings, distances, loaded_poses, path_length, plan

GA = GASettings(population=8, accuracy_generations=4, front_generations=2)


@pytest.fixture(scope="module")
def robot():
    return load_robot("ur5")


@pytest.fixture(scope="module")
def model(robot):
    return CompliantModel(Parameterization(robot, "complete"))


def _plan(robot, model, masses, seed=0):
    return plan(
        robot, 15, model=model, candidates=300, seed=seed, ga=GA,
        payloads_kg=masses, target_payload_kg=5.0,
    )  # fmt: skip


def test_loaded_poses(robot, model):
    q = robot.sample_configurations(3, np.random.default_rng(0))
    candidates, targets = loaded_poses(model, q, q[:2], (0.0, 2.0, 5.0), 5.0)
    assert candidates.shape == (9, 7) and targets.shape == (2, 7)
    assert np.array_equal(candidates[3:6, :6], q) and np.all(candidates[3:6, 6] == 2.0)
    rigid = Parameterization(robot, "complete")
    assert loaded_poses(rigid, q, q, None, 0.0)[0] is q
    with pytest.raises(ConfigError, match="the model is rigid"):
        loaded_poses(rigid, q, q, (0.0, 5.0), 5.0)
    with pytest.raises(ConfigError, match="payload -1.0 kg: expected a mass >= 0 kg"):
        loaded_poses(model, q, q, (0.0, -1.0), 5.0)


def test_the_payload_column_is_no_joint_travel(robot):
    q = robot.sample_configurations(5, np.random.default_rng(1))
    loaded = np.column_stack([q, [0.0, 5.0, 0.0, 5.0, 2.0]])
    assert np.array_equal(distances(loaded), distances(q))
    assert path_length(loaded) == path_length(q)


def test_payload_candidates_buy_accuracy_under_the_task_load(robot, model):
    loaded = _plan(robot, model, (0.0, 5.0))
    unloaded = _plan(robot, model, (0.0,))
    assert loaded.q.shape == (15, 7) and set(loaded.q[:, 6]) <= {0.0, 5.0}
    assert loaded.candidates == 600 and unloaded.candidates == 300
    assert np.all(unloaded.q[:, 6] == 0.0)
    best = loaded.methods["ga"]["targets_mm"]
    assert best <= loaded.methods["random"]["targets_mm"] / 1.5
    # the 5 kg deflection at the targets, extrapolated from the arm's own weight
    assert best * 3 < unloaded.methods["ga"]["targets_mm"]
    assert np.count_nonzero(loaded.q[:, 6]) >= 8  # most chosen poses carry the product
    again = _plan(robot, model, (0.0, 5.0))
    assert np.array_equal(again.q, loaded.q)
