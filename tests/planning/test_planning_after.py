"""Planning after poses measured already: every figure is the union's (given + chosen)."""

from __future__ import annotations

import numpy as np
import pytest

from study.errors import ConfigError
from study.kinematics import load_robot, sample_feasible
from study.models import Parameterization
from study.planning import DesignSpace, GASettings, default_targets_q, greedy, plan

NOISE_M = 2e-5
GIVEN = 20
FAST = GASettings(population=8, accuracy_generations=2, front_generations=2)


@pytest.fixture(scope="module")
def robot():
    return load_robot("ur5")


@pytest.fixture(scope="module")
def poses(robot):
    """Given poses (G, 6) and candidates (C, 6), two independent draws."""
    given = sample_feasible(robot, GIVEN, np.random.default_rng(11))
    candidates = sample_feasible(robot, 300, np.random.default_rng(12))
    return given, candidates


@pytest.fixture(scope="module")
def spaces(robot, poses):
    """The same candidates with the given poses, and a space holding both as candidates."""
    given, candidates = poses
    model, targets = Parameterization(robot, "complete"), default_targets_q(robot)
    after = DesignSpace(model, candidates, targets, NOISE_M, given_q=given)
    stacked = DesignSpace(model, np.vstack([given, candidates]), targets, NOISE_M)
    scratch = DesignSpace(model, candidates, targets, NOISE_M)
    return after, stacked, scratch


@pytest.mark.parametrize("n", [0, 1, 8])
def test_criteria_are_those_of_the_union(spaces, n):
    """A set's figures after G given poses are the figures of given ∪ set without them.

    With n = 1 the union (21 poses) sees all 25 parameters while the set alone cannot.
    """
    after, stacked, _ = spaces
    chosen = np.arange(5, 5 + 3 * n, 3)
    union = np.concatenate([np.arange(GIVEN), chosen + GIVEN])
    mine, theirs = after.criteria(chosen), stacked.criteria(union)
    assert set(mine) == set(theirs)
    for key, value in theirs.items():
        assert np.allclose(mine[key], value, rtol=1e-9, atol=0), key
    assert np.isfinite(mine["targets_mm"])
    assert np.isclose(after.cost(chosen), stacked.cost(union), rtol=1e-9, atol=0)


def test_greedy_after_given_poses_picks_for_the_union(spaces):
    """Greedy from the given poses picks other poses than from scratch, and a better union."""
    after, _, scratch = spaces
    picked, from_scratch = greedy(after, 8), greedy(scratch, 8)
    assert set(picked.tolist()) != set(from_scratch.tolist())
    mine = after.criteria(picked)["targets_mm"]
    assert mine <= after.criteria(from_scratch)["targets_mm"]
    assert after.cost(picked) <= after.cost(from_scratch)


def test_given_poses_of_another_width_are_refused(robot, poses):
    given, candidates = poses
    with pytest.raises(ConfigError, match=r"given poses of shape \(20, 5\): expected \(G, 6\)"):
        DesignSpace(
            Parameterization(robot, "complete"), candidates, candidates[:2], given_q=given[:, :5]
        )


def test_plan_after_given_poses(robot, poses):
    """Two poses are too few from scratch (25 parameters), enough after 20 given ones."""
    given, _ = poses
    with pytest.raises(ConfigError, match="need at least 9 poses"):
        plan(robot, 2, candidates=100, ga=FAST)
    result = plan(robot, 2, candidates=100, ga=FAST, given_q=given)
    assert result.q.shape == (2, 6) and result.given == GIVEN
    alone = result.given_figures["targets_mm"]
    assert all(v["targets_mm"] < alone for v in result.methods.values())
    with pytest.raises(ConfigError, match="need at least 6 poses after the 3 given"):
        plan(robot, 1, candidates=100, ga=FAST, given_q=given[:3])
