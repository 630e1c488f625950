"""The hidden truth of a simulated serial arm: seeded errors on every joint placement.

The truth's Pinocchio model is checked against the calibration model it realises
(:class:`study.models.SerialParameterization`, CasADi), at the same drawn errors.
"""

from __future__ import annotations

import numpy as np
import pytest

from study import load_robot
from study.errors import ConfigError
from study.models import SerialParameterization
from study.simulation import (
    PLACEMENT_SIGMA_M,
    PLACEMENT_SIGMA_RAD,
    draw_placement_errors,
    make_truth,
)

POSITION_TOL_M = 1e-12


@pytest.fixture(scope="module", params=["z1", "tiago"])
def arm(request):
    return load_robot(request.param)


def test_truth_is_the_serial_model_at_the_drawn_errors(arm):
    truth = make_truth(arm, "placement-errors:seed=4", np.random.default_rng(0))
    model = SerialParameterization(arm, "known", "known")
    x = draw_placement_errors(
        model, np.random.default_rng(4), PLACEMENT_SIGMA_M, PLACEMENT_SIGMA_RAD
    )
    q = arm.sample_configurations(50, np.random.default_rng(1))
    np.testing.assert_allclose(truth.tool_position(q), model.positions(q, x), atol=POSITION_TOL_M)
    miss = np.linalg.norm(truth.tool_position(q) - arm.tool_position(q), axis=1)
    assert miss.mean() > 1e-3  # the errors move the tool by millimetres


def test_seed_and_scale(arm):
    q = arm.sample_configurations(20, np.random.default_rng(2))
    fixed = [make_truth(arm, "placement-errors:seed=2", np.random.default_rng(s)) for s in (0, 1)]
    assert np.array_equal(fixed[0].tool_position(q), fixed[1].tool_position(q))
    drawn = [make_truth(arm, "placement-errors", np.random.default_rng(s)) for s in (0, 1)]
    assert not np.array_equal(drawn[0].tool_position(q), drawn[1].tool_position(q))
    zero = make_truth(arm, "placement-errors:length_mm=0,angle_mrad=0", np.random.default_rng(0))
    np.testing.assert_allclose(zero.tool_position(q), arm.tool_position(q), atol=POSITION_TOL_M)


def test_drawn_errors_have_the_named_sigmas():
    model = SerialParameterization(load_robot("tiago"), "known", "known")
    rng = np.random.default_rng(0)
    x = np.array([draw_placement_errors(model, rng, 1e-3, 2e-3) for _ in range(400)])
    lengths, angles = x[:, ~model.is_angle], x[:, model.is_angle]
    # 400 × 24 draws each: the sample σ within 5 % (its relative error is about 0.7 %)
    assert abs(lengths.std() / 1e-3 - 1) < 0.05 and abs(angles.std() / 2e-3 - 1) < 0.05


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("factory-like:seed=1", "no D-H table to perturb"),
        ("offsets", "expected 'placement-errors"),
        ("placement-errors:scale=2", "unknown setting 'scale'"),
        ("placement-errors:angle_mrad=x", "angle_mrad must be a number"),
        ("placement-errors:seed=0.5", "seed must be a whole number"),
    ],
)
def test_bad_specs(spec, match):
    with pytest.raises(ConfigError, match=match):
        make_truth(load_robot("z1"), spec, np.random.default_rng(0))


def test_the_truths_an_arm_takes_follow_what_it_has():
    """A typed 6R D-H table opens the D-H truths; placement errors serve every arm."""
    from study.cli._simulate import _truth_help
    from study.simulation import default_truth, truth_kinds

    ur5 = load_robot("ur5")
    assert truth_kinds(ur5) == ("factory-like", "offsets", "factory", "placement-errors")
    assert default_truth(ur5) == "factory-like:seed=1"
    for name in ("z1", "tiago", "wam"):
        arm = load_robot(name)
        assert truth_kinds(arm) == ("placement-errors",), name
        assert default_truth(arm) == "placement-errors:seed=1", name
    with pytest.raises(ConfigError, match="'wam' has no D-H table to perturb"):
        make_truth(load_robot("wam"), "offsets", np.random.default_rng(0))
    q = ur5.sample_configurations(50, np.random.default_rng(3))
    nominal = make_truth(ur5, "placement-errors:length_mm=0,angle_mrad=0", np.random.default_rng(0))
    assert np.allclose(nominal.tool_position(q), ur5.tool_position(q), atol=1e-12)
    drawn = make_truth(ur5, "placement-errors:seed=2", np.random.default_rng(0))
    miss_mm = np.linalg.norm(drawn.tool_position(q) - ur5.tool_position(q), axis=1) * 1e3
    assert 1.0 < miss_mm.mean() < 10.0  # 24 errors of σ 1 mm / 1 mrad on a 1 m arm
    text = _truth_help()
    assert text.count("needs a 6R D-H table") == 2 and "(every arm)" in text
