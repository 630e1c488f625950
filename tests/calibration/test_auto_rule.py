"""``--model auto`` (the staged rule): no non-geometric term without it, the term with it.

Simulated cells (known truths, 0.02 mm noise per axis) as in benchmarks/bench_choice.py:
the complete model with 0.2 mm / 0.2 mrad link errors, plus K = 2 joint harmonics or
joint compliances under gravity, or nothing.
"""

from __future__ import annotations

import numpy as np
import pytest

from study import load_robot
from study.calibration import (
    AUTO_RULE,
    DEFAULT_RULE,
    FAST_SETTINGS,
    STAGED,
    calibrate_model,
    fit_residual_map,
    keep_residual_map,
    model_for,
    model_inputs,
)
from study.measurements import Measurements
from study.models import (
    CompliantModel,
    HarmonicModel,
    Parameterization,
    model_family,
    serial_model,
)

NOISE_M = 2e-5


def _truth(robot, kind, rows, seed=0):
    rng = np.random.default_rng(100 + seed)
    if robot.dh is None:  # no six-row D-H table: the chain family's complete model
        base = serial_model(robot, rows, "complete", "known", "known")
    else:
        base = Parameterization(robot, "complete")
    xb = rng.normal(0, 2e-4, base.n)
    if kind == "harmonic":
        model = HarmonicModel(base, 2)
        amplitudes = rng.normal(0, 5e-4, (model.n_joints, 4))
        amplitudes[5:] = 0.0  # joint 6 turns the tool point about itself: unseen
        return model, np.r_[xb, amplitudes.ravel()]
    if kind == "compliant":
        model = CompliantModel(base, robot.spec.payload_com_in_tool_m)
        scale = 5e-5 if robot.name == "z1" else 2e-5  # the Z1's torques are a few Nm
        return model, np.r_[xb, scale * np.array([0, 1, 1, 1, 1, 0.0])]
    return base, xb


def _cell(robot, kind, n, seed=0, noise_m=NOISE_M):
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(n, rng)
    rows = Measurements.from_arrays(q, np.zeros((n, 3)), source="probe")
    model, x = _truth(robot, kind, rows, seed)
    points = model.positions(model_inputs(model, rows), x) + rng.normal(0, noise_m, (n, 3))
    return Measurements.from_arrays(q, points, source=f"<{kind} truth>")


def _rigid_leftover_m(robot, exact):
    """Per-axis RMS the complete rigid model leaves on noise-free rows, m."""
    result = calibrate_model(robot, exact, FAST_SETTINGS, Parameterization(robot, "complete"))
    residual = result.model.positions(model_inputs(result.model, exact), result.x)
    return float(np.sqrt(np.mean(np.square(residual - exact.positions_m)))), result


def _terms(name):
    return {term for term in ("compliance", "harmonics") if term in name}


def test_one_rule_for_every_arm_is_the_default():
    assert AUTO_RULE == "one_se_step" and DEFAULT_RULE == STAGED == "staged"
    for name in ("ur5", "tiago"):  # a D-H arm and a chain: the same rule, in stages
        robot = load_robot(name)
        _, choice = model_for(robot, _cell(robot, "geometric", 60), "auto")
        assert choice["rule"] == AUTO_RULE and len(choice["stages"]) == 2, name
        assert any("harmonics" in row["name"] for row in choice["table"]), name


@pytest.mark.parametrize(
    ("robot_name", "kind", "expected"),
    [
        ("z1", "geometric", set()),
        ("z1", "compliant", {"compliance"}),
        ("z1", "harmonic", {"harmonics"}),
        ("ur5", "compliant", {"compliance"}),
    ],
)
def test_auto_chooses_a_term_only_where_the_truth_has_it(robot_name, kind, expected):
    robot = load_robot(robot_name)
    _, choice = model_for(robot, _cell(robot, kind, 120), "auto")  # the default: staged
    names = {row["name"] for row in choice["table"]}
    # every arm's auto considers compliance (the URDFs have inertias) and harmonics
    assert any("compliance" in n for n in names) and any("harmonics" in n for n in names)
    assert choice["rule"] == AUTO_RULE  # the one rule of every arm, at each stage
    assert _terms(choice["chosen"]) == expected, choice["chosen"]
    assert choice["stages"][-1] == choice["chosen"]


@pytest.mark.parametrize("kind", ["geometric", "compliant"])
def test_a_single_stage_rule_on_a_dh_arm_chooses_compliance_only_where_the_truth_has_it(kind):
    """``--model-choice one_se_step`` (one stage, no harmonics) weighs ``+compliance`` too."""
    robot, n = load_robot("ur5"), 120
    _, choice = model_for(robot, _cell(robot, kind, n), "auto", rule="one_se_step")
    names = {row["name"] for row in choice["table"]}
    assert choice["rule"] == "one_se_step" and not any("harmonics" in n for n in names)
    candidates = model_family(robot).candidates(robot, "known", "known")
    assert {"dh+compliance", "complete+compliance"} <= set(candidates)  # it has inertias
    geometric, final = choice["stages"]  # the geometric choice, then it or its +compliance
    assert geometric + "+compliance" in names and final == choice["chosen"]
    if kind == "compliant":
        # the truth's twist is one the geometry cannot absorb: what the complete rigid
        # model leaves on the noise-free rows is many times the noise floor σ·√(p/3n)
        leftover_m, rigid = _rigid_leftover_m(robot, _cell(robot, kind, n, noise_m=0.0))
        floor_m = NOISE_M * np.sqrt(int(rigid.identified.sum()) / (3 * n))
        assert leftover_m > 10 * floor_m
    assert ("compliance" in choice["chosen"]) == (kind == "compliant"), choice["chosen"]


def _map_decision(signal_m, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (150, 6))
    smooth = signal_m * np.column_stack([np.sin(q[:, 1]), np.cos(q[:, 2]), np.sin(q[:, 3])])
    residual = smooth + rng.normal(0, NOISE_M, smooth.shape)
    fitted = fit_residual_map(q, residual, seed)
    return keep_residual_map("aicc", residual, 25.0, fitted, q, {})


def test_the_residual_map_is_kept_only_for_a_smooth_residual():
    """Stage 3 under AICc (``--model-choice aicc``); the one-SE form is the CLI test's."""
    assert not _map_decision(0.0)["keep"]
    kept = _map_decision(5 * NOISE_M)
    assert kept["keep"] and kept["aicc_with"] < kept["aicc_without"] - 2


def _smooth_stage(signal_m, n=150, seed=0):
    """A UR5 cell (a geometric truth plus a smooth residual), its complete fit and map.

    Returns ``(inside, p, fitted, q, cv)``: the fit's residuals and effective parameters,
    the map on them, the rows' angles and the 5-fold CV with the map.
    """
    from study.calibration import PER_FOLD, cv_residuals, effective_parameters

    robot = load_robot("ur5")
    rows = _cell(robot, "geometric", n, seed)
    q = rows.q
    smooth = signal_m * np.column_stack([np.sin(q[:, 1] + q[:, 2]), np.cos(q[:, 0]), 0 * q[:, 0]])
    rows = Measurements.from_arrays(q, rows.positions_m + smooth, source="<smooth residual>")
    model = Parameterization(robot, "complete")
    result = calibrate_model(robot, rows, FAST_SETTINGS, model)
    inside = rows.positions_m - result.model.positions(model_inputs(model, rows), result.x)
    fitted = fit_residual_map(q, inside, seed)
    factory = lambda r, m: Parameterization(r, "complete")  # noqa: E731
    # as calibrate judges up to HYPER_ROWS rows: each fold's map its own hyperparameters
    cv = cv_residuals(robot, rows, factory, 5, seed, FAST_SETTINGS, PER_FOLD)
    return inside, effective_parameters(result), fitted, q, cv


def _one_rule_map_decision(signal_m, n=150, seed=0):
    """Stage 3 under the one rule on a UR5 cell: a geometric truth plus a smooth residual."""
    return keep_residual_map(AUTO_RULE, *_smooth_stage(signal_m, n, seed))


def test_the_one_rule_keeps_the_map_only_for_a_smooth_residual():
    """A coupled sin(q2 + q3) error no candidate term models: the map takes it, not noise."""
    assert not _one_rule_map_decision(0.0)["keep"]
    kept = _one_rule_map_decision(10 * NOISE_M)  # 0.2 mm: what the rigid model cannot absorb
    assert kept["keep"], kept
    assert kept["cv_rms_mm_with"] + kept["cv_rms_se_mm_with"] < kept["cv_rms_mm_without"]


def _line(name, rms, se, p):
    return {"name": name, "parameters": p, "cv_rms_mm": rms, "cv_rms_se_mm": se}


def test_the_map_stage_weighs_the_map_over_the_first_stage():
    """S1+map below S2+map by more than one SE is chosen; within one SE, the fewer parameters."""
    from study.calibration._auto import choose_map_stage

    last = [_line("G+T", 0.48, 0.01, 45), _line("G+T+map", 0.275, 0.006, 400)]
    assert choose_map_stage(last)["name"] == "G+T+map"
    assert choose_map_stage([*last, _line("G+map", 0.250, 0.005, 380)])["name"] == "G+map"
    assert choose_map_stage([*last, _line("G+map", 0.279, 0.005, 380)])["name"] == "G+map"
    assert choose_map_stage([*last, _line("G+map", 0.279, 0.005, 420)])["name"] == "G+T+map"
    assert choose_map_stage([*last, _line("G+map", 0.29, 0.005, 380)])["name"] == "G+T+map"
    plain = [_line("G+T", 0.0373, 0.0011, 45), _line("G+T+map", 0.0380, 0.0011, 495)]
    assert choose_map_stage([*plain, _line("G+map", 0.36, 0.017, 475)])["name"] == "G+T"


@pytest.mark.parametrize("signal", [0.0, 10 * NOISE_M])
def test_the_map_stage_on_one_choice_decides_as_keep_residual_map(signal):
    """With the stage-2 choice's two lines alone, the one-SE line is keep_residual_map's."""
    from study.calibration._auto import choose_map_stage, map_stage_lines

    inside, p, fitted, q, cv = _smooth_stage(signal)
    kept = keep_residual_map(AUTO_RULE, inside, p, fitted, q, cv)["keep"]
    lines = map_stage_lines("complete", p, fitted, q, cv)
    assert [line["name"] for line in lines] == ["complete", "complete+map"]
    assert choose_map_stage(lines)["name"] == ("complete+map" if kept else "complete")
    assert kept == (signal > 0)
