"""The factory-like truth: gauge-fixed link errors, their measured magnitudes, the seeded draw."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import needs_data

from study.errors import ConfigError
from study.simulation import (
    FACTORY_FILES,
    FACTORY_LINK_SIGMA_MM_DEG,
    chain_from_errors,
    draw_factory_like,
    factory_chain,
    link_errors,
    make_truth,
)

#: Tool poses of two descriptions of one chain agree to this (m): rounding only.
SAME_CHAIN_TOL_M = 1e-12
needs_factory = needs_data(*FACTORY_FILES.values())


def _tool_poses(robot, links, tool, q):
    return robot.tool_pose(q, model=robot.model_with_links(links, tool))


def _q(robot, n=50, seed=3):
    return robot.sample_configurations(n, np.random.default_rng(seed))


def test_the_nominal_chain_has_no_error(robot):
    errors = link_errors(robot, robot.link_transforms(), robot.tool_in_flange)
    assert np.abs(errors).max() < 1e-12


def test_the_gauge_fixed_errors_describe_the_same_robot(robot):
    """Re-expressing a drawn chain in the fixed gauge changes no tool pose."""
    links, tool = draw_factory_like(robot, np.random.default_rng(5), scale=3.0)
    errors = link_errors(robot, links, tool)
    assert np.abs(errors[0]).max() < 1e-12  # joint 1 defines the base frame
    assert np.abs(errors[:6, 5]).max() < 1e-12  # no twist about the joint axes
    again = chain_from_errors(robot, errors)
    q = _q(robot)
    gap = np.abs(_tool_poses(robot, *again, q) - _tool_poses(robot, links, tool, q)).max()
    assert gap < SAME_CHAIN_TOL_M


@needs_factory
@pytest.mark.parametrize("name", sorted(FACTORY_FILES))
def test_a_real_calibration_in_the_fixed_gauge_is_the_same_robot(robot, name):
    """calibconf's D-H deltas of hundreds of metres become sub-mm link errors, same robot."""
    links, tool, _ = factory_chain(robot, name)
    errors = link_errors(robot, links, tool)
    assert np.abs(errors[:, :3]).max() < 5.0  # mm: a real UR5's links are off by mm at most
    q = _q(robot)
    again = _tool_poses(robot, *chain_from_errors(robot, errors), q)
    assert np.abs(again - _tool_poses(robot, links, tool, q)).max() < 1e-9


@needs_factory
def test_the_constants_are_the_measured_magnitudes(robot):
    """FACTORY_LINK_SIGMA_MM_DEG is the RMS over the three real files (benchmarks/factory_errors.py)."""
    errors = [link_errors(robot, *factory_chain(robot, name)[:2]) for name in FACTORY_FILES]
    rms = np.sqrt(np.mean(np.square(errors), axis=0))
    np.testing.assert_allclose(FACTORY_LINK_SIGMA_MM_DEG, rms, atol=0.5e-4)


@needs_factory
def test_drawn_truths_miss_like_the_real_robots(robot):
    """The nominal model's mean miss: the median over draws lies within the real robots' range."""
    q = _q(robot, 200)
    nominal = robot.tool_position(q)

    def miss_mm(links, tool):
        model = robot.model_with_links(links, tool)
        return np.linalg.norm(robot.tool_position(q, model=model) - nominal, axis=1).mean() * 1e3

    real = [miss_mm(*factory_chain(robot, name)[:2]) for name in FACTORY_FILES]
    rng = np.random.default_rng(0)
    drawn = [miss_mm(*draw_factory_like(robot, rng)) for _ in range(40)]
    assert min(real) < np.median(drawn) < max(real)


def test_joints_2_to_4_are_a_few_mrad_off_parallel(robot):
    rng, angles = np.random.default_rng(1), []
    for _ in range(40):
        links, _ = draw_factory_like(robot, rng)
        pose, z = np.eye(4), []
        for link in links:
            pose = pose @ link
            z.append(pose[:3, 2])
        angles += [np.arccos(np.clip(z[i] @ z[i + 1], -1, 1)) * 1e3 for i in (1, 2)]
    assert 1.0 < np.median(angles) < 10.0


def test_factory_like_is_seeded(robot):
    q = _q(robot)
    one = make_truth(robot, "factory-like", np.random.default_rng(4)).tool_pose(q)
    same = make_truth(robot, "factory-like", np.random.default_rng(4)).tool_pose(q)
    other = make_truth(robot, "factory-like", np.random.default_rng(5)).tool_pose(q)
    fixed = make_truth(robot, "factory-like:seed=4", np.random.default_rng(9)).tool_pose(q)
    assert np.array_equal(one, same) and np.array_equal(one, fixed)
    assert not np.allclose(one, other, atol=1e-5)


def test_scale_zero_is_the_nominal_robot(robot):
    q = _q(robot)
    truth = make_truth(robot, "factory-like:scale=0", np.random.default_rng(0))
    assert np.abs(truth.tool_position(q) - robot.tool_position(q)).max() < SAME_CHAIN_TOL_M


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("factory-like:sed=1", "unknown setting 'sed'; expected seed or scale"),
        ("factory-like:seed=1.5", "seed must be a whole number"),
        ("factory-like:scale=-1", "scale must be >= 0"),
        ("factory-like:seed=x", "seed must be a number"),
    ],
)
def test_bad_factory_like_specs(robot, spec, message):
    with pytest.raises(ConfigError, match=message):
        make_truth(robot, spec, np.random.default_rng(0))
