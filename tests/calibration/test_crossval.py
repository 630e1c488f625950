"""K-fold cross-validation, the frame+tool-only model, and the model choice."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import SHARED_DATA, needs_data

from study import IdentificationError, load_robot
from study.calibration import (
    FAST_SETTINGS,
    calibrate,
    choose_model,
    fit,
    fold_indices,
    holdout_check,
    kfold_residuals,
    noise_per_axis_mm,
)
from study.measurements import Measurements, read_measurements
from study.models import CANDIDATES, Parameterization, SubsetParameterization, frame_and_tool_only
from study.simulation import MeasuringDevice, make_truth

SEED = 7
JACOBIAN_TOL = 1e-6  # m per unit parameter: CasADi against central differences
FD_STEP = 1e-6
EXACT_TOL_MM = 1e-6  # a noise-free fit of the right model
NOISE_RATIO = (0.6, 1.6)  # estimated / true noise, on 60 poses
DEVICE_POSE = (
    0.8,
    -0.3,
    0.5,
    0.3,
    -0.2,
    1.0,
)  # x, y, z (m), roll, pitch, yaw (rad): base in device
MARKER_M = (0.03, -0.12, 0.01)  # measured point in tool0, m (like the UR10e file's marker)
# The real UR10e file (notes/methods.md): trained on 16 rows, the frame+tool model holds out at
# about 4 mm (FIGAROH: 4.11 mm; what ~2.2 mm of noise per axis explains for 9 parameters from
# 48 coordinates: 2.2·√3·√(1 + 9/48) = 4.15 mm); the figure to reach with a model chosen by
# CV on the training rows only.
REAL_HOLDOUT_TARGET_MM = 4.0
# The split and fold seeds of the held-out check: the figure is their median (one split of 23
# rows moves it by +-1 mm). Seed 1: held-out rows 1, 7, 12, 16, 20, 21, 22 (0-based).
REAL_SEEDS = range(7)
REAL_NOISE_RANGE_MM = (1.5, 2.5)  # per axis, from the residuals
NOMINAL_FLOOR_MM = 50.0  # the unknown marker alone puts the nominal model this far off

FIGAROH_FILE = SHARED_DATA / "figaroh_ur10e_calibration.csv"
needs_figaroh = needs_data(FIGAROH_FILE.name)


def device_pose():
    from pinocchio import rpy

    out = np.eye(4)
    out[:3, :3] = rpy.rpyToMatrix(*DEVICE_POSE[3:])
    out[:3, 3] = DEVICE_POSE[:3]
    return out


def tracker_measurements(robot, truth_model, poses, noise_m, seed):
    """Points of a marker on ``truth_model``'s tool0, seen by a tracker at DEVICE_POSE."""
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(poses, rng)
    marker = np.append(MARKER_M, 1.0)
    points = (device_pose() @ (robot.tool_pose(q, model=truth_model) @ marker).T).T[:, :3]
    return Measurements.from_arrays(
        q, points + rng.normal(0.0, noise_m, points.shape), source="<tracker>"
    )


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


def test_subset_matches_its_base(ur5):
    rng = np.random.default_rng(SEED)
    base = Parameterization(ur5, "complete", device_pose(), "unknown", "unknown")
    model = SubsetParameterization(base, ["joint2_rx_rad", "tool_dy_m", "frame_dz_m"], "some")
    assert model.n == 3 and model.names == ("joint2_rx_rad", "tool_dy_m", "frame_dz_m")
    assert (model.kind, model.measurement_frame, model.tool_point, model.robot) == (
        "complete",
        "unknown",
        "unknown",
        ur5,
    )
    q = ur5.sample_configurations(7, rng)
    x = rng.normal(0.0, 1e-3, 3)
    full = model.full(x)
    np.testing.assert_array_equal(full[model.index], x)
    assert np.count_nonzero(full) == 3
    np.testing.assert_allclose(model.positions(q, x), base.positions(q, full), atol=1e-15)
    np.testing.assert_allclose(
        model.jacobians(q, x), base.jacobians(q, full)[:, :, model.index], atol=1e-15
    )
    np.testing.assert_allclose(model.batch(q)(x[None])[0], model.positions(q, x), atol=1e-12)
    np.testing.assert_allclose(
        model.prior_sigma(1e-3, 1e-3), base.prior_sigma(1e-3, 1e-3)[model.index]
    )
    np.testing.assert_allclose(model.measurement_frame_pose(x), base.measurement_frame_pose(full))
    assert model.describe()["free_parameters"] == list(model.names)
    numeric = np.stack(
        [
            (model.positions(q, x + FD_STEP * e) - model.positions(q, x - FD_STEP * e))
            / (2 * FD_STEP)
            for e in np.eye(3)
        ],
        axis=2,
    )
    np.testing.assert_allclose(model.jacobians(q, x), numeric, atol=JACOBIAN_TOL)
    with pytest.raises(IdentificationError, match="not in the complete model"):
        SubsetParameterization(base, ["d_a_m[0]"])


def test_frame_and_tool_only_recovers_frame_and_marker(ur5):
    data = tracker_measurements(ur5, ur5.model, 30, 0.0, SEED)
    model = CANDIDATES["frame+tool"](ur5, data)
    assert model.names == ("tool_x_m", "tool_y_m", "tool_z_m") + tuple(
        f"frame_{a}" for a in ("dx_m", "dy_m", "dz_m", "rx_rad", "ry_rad", "rz_rad")
    )
    result = calibrate(ur5, data, FAST_SETTINGS, model=model, progress=False)
    assert result.identified.all()
    assert result.residuals["train"]["after"]["rms_mm"] < EXACT_TOL_MM
    np.testing.assert_allclose(result.x[:3], MARKER_M, atol=1e-9)
    np.testing.assert_allclose(model.measurement_frame_pose(result.x), device_pose(), atol=1e-9)
    with pytest.raises(IdentificationError, match="neither"):
        frame_and_tool_only(Parameterization(ur5, "dh"))


def test_fold_indices_partition():
    folds = fold_indices(23, 5, SEED)
    assert sorted(np.concatenate(folds).tolist()) == list(range(23))
    assert sorted(len(f) for f in folds) == [4, 4, 5, 5, 5]
    assert all(np.array_equal(a, b) for a, b in zip(folds, fold_indices(23, 5, SEED), strict=True))
    assert len(fold_indices(6, 6, 0)) == 6
    for bad in (1, 24):
        with pytest.raises(IdentificationError, match="k-fold"):
            fold_indices(23, bad, 0)


def test_kfold_pools_the_held_out_rows(ur5):
    noise_m = 2e-3
    data = tracker_measurements(ur5, ur5.model, 60, noise_m, SEED + 1)
    cv = kfold_residuals(ur5, data, FAST_SETTINGS, CANDIDATES["frame+tool"], k=5, seed=SEED)
    assert cv["folds"] == 5 and cv["rows"] == 60 and cv["failed"] is None
    fold_sizes = [len(f) for f in cv["fold_rows"]]
    pooled = math.sqrt(
        sum(n * r**2 for n, r in zip(fold_sizes, cv["fold_rms_mm"], strict=True)) / 60
    )
    assert math.isclose(cv["rms_mm"], pooled)
    floor = math.sqrt(3) * noise_m * 1e3
    assert NOISE_RATIO[0] * floor < cv["rms_mm"] < NOISE_RATIO[1] * floor
    assert np.mean(cv["fold_train_rms_mm"]) < cv["rms_mm"]
    again = kfold_residuals(ur5, data, FAST_SETTINGS, CANDIDATES["frame+tool"], k=5, seed=SEED)
    assert again["errors_mm"] == cv["errors_mm"]


def test_nominal_candidate_fits_nothing(ur5):
    data = tracker_measurements(ur5, ur5.model, 12, 0.0, SEED + 2)
    model = CANDIDATES["nominal"](ur5, data)
    x, fitted, rms = fit(ur5, data, FAST_SETTINGS, model)
    assert model.n == 0 and fitted == 0 and x.shape == (0,)
    marker_mm = np.linalg.norm(MARKER_M) * 1e3
    assert 0.1 * marker_mm < rms < marker_mm  # the Kabsch frame absorbs part of the marker


def test_a_failed_fold_makes_the_candidate_infeasible(ur5):
    data = tracker_measurements(ur5, ur5.model, 8, 1e-4, SEED + 3)
    cv = kfold_residuals(ur5, data, FAST_SETTINGS, CANDIDATES["complete+frame+tool"], k=4, seed=0)
    assert cv["failed"] and math.isinf(cv["rms_mm"])


def test_choice_is_small_when_noise_dominates(ur5):
    truth = make_truth(ur5, "offsets", np.random.default_rng(SEED + 4)).model  # 0.5 mm, 0.05 deg
    data = tracker_measurements(ur5, truth, 16, 2e-3, SEED + 4)
    choice = choose_model(
        ur5, data, ["frame+tool", "dh+frame+tool", "complete+frame+tool"], k=5, seed=SEED
    )
    assert choice["chosen"] == "frame+tool"
    names = [row["name"] for row in choice["table"]]
    assert names == ["frame+tool", "dh+frame+tool", "complete+frame+tool"]
    assert choice["model"].n == 9 and choice["x"].shape == (9,)


@pytest.mark.slow
def test_choice_is_the_kinematics_when_the_data_carry_it(ur5):
    rng = np.random.default_rng(SEED + 5)
    truth = make_truth(ur5, "offsets:length_mm=1,angle_deg=0.1", rng).model
    q = ur5.sample_configurations(40, rng)
    positions, _, _ = MeasuringDevice(noise_m=2e-5).measure(
        device_pose() @ ur5.tool_pose(q, model=truth), rng
    )
    data = Measurements.from_arrays(q, positions)
    choice = choose_model(
        ur5, data, ["frame+tool", "dh+frame+tool", "complete+frame+tool"], k=5, seed=SEED
    )
    # D-H offsets: both kinematic models reach the noise; the smaller one is chosen
    assert choice["chosen"] == "dh+frame+tool"
    table = {row["name"]: row for row in choice["table"]}
    assert table["dh+frame+tool"]["cv_rms_mm"] < 0.1 < table["frame+tool"]["cv_rms_mm"]
    assert table["complete+frame+tool"]["cv_rms_mm"] < 0.1
    assert choice["noise_mm_per_axis"] < 0.05


def test_unknown_rule_and_candidates_are_refused(ur5):
    data = tracker_measurements(ur5, ur5.model, 10, 0.0, SEED)
    with pytest.raises(IdentificationError, match="rule"):
        choose_model(ur5, data, rule="best")
    with pytest.raises(IdentificationError, match="candidates"):
        choose_model(ur5, data, ["frame+tool", "everything"])


# --- the real UR10e file ---------------------------------------------------------------
@pytest.fixture(scope="module")
def figaroh():
    robot = load_robot("ur10e")
    return robot, read_measurements(
        FIGAROH_FILE, mapping="figaroh_ur10e", robot=robot, frame="device"
    )


@needs_figaroh
def test_real_file_kfold_prefers_frame_and_tool(figaroh):
    robot, data = figaroh
    cv = {
        name: kfold_residuals(robot, data, FAST_SETTINGS, CANDIDATES[name], k=5, seed=0)["rms_mm"]
        for name in CANDIDATES
    }
    assert cv["nominal"] > NOMINAL_FLOOR_MM
    assert cv["frame+tool"] < cv["dh+frame+tool"] < cv["complete+frame+tool"]
    assert cv["frame+tool"] < 1.05 * REAL_HOLDOUT_TARGET_MM


@pytest.mark.slow
@needs_figaroh
def test_real_file_holdout_with_the_model_chosen_by_cv(figaroh):
    robot, data = figaroh
    checks = [holdout_check(robot, data, seed) for seed in REAL_SEEDS]
    assert checks[1]["holdout_rows"] == [1, 7, 12, 16, 20, 21, 22]
    assert all(check["chosen"] == "frame+tool" for check in checks)
    held = np.median([check["holdout_rms_mm"] for check in checks])
    assert held <= REAL_HOLDOUT_TARGET_MM
    assert np.median([check["train_rms_mm"] for check in checks]) < held
    noise = [check["choice"]["noise_mm_per_axis"] for check in checks]
    assert REAL_NOISE_RANGE_MM[0] < np.median(noise) < REAL_NOISE_RANGE_MM[1]
    for check in checks:  # more parameters always fit the training rows better
        assert check["candidates"]["dh+frame+tool"]["train_rms_mm"] < check["train_rms_mm"]


@needs_figaroh
def test_real_file_noise_estimate(figaroh):
    robot, data = figaroh
    model = CANDIDATES["frame+tool"](robot, data)
    x, fitted, _ = fit(robot, data, FAST_SETTINGS, model)
    assert fitted == 9
    assert (
        REAL_NOISE_RANGE_MM[0] < noise_per_axis_mm(model, x, data, fitted) < REAL_NOISE_RANGE_MM[1]
    )


def test_model_from_description_round_trip(ur5):
    from study.models import model_from_description

    data = tracker_measurements(ur5, ur5.model, 12, 0.0, SEED + 6)
    rng = np.random.default_rng(SEED + 6)
    for name in ("frame+tool", "theta+frame+tool", "complete+frame+tool"):
        model = CANDIDATES[name](ur5, data)
        again = model_from_description(ur5, model.describe(), model.base_in_measurement)
        assert again.names == model.names and type(again) is type(model)
        x = rng.normal(0.0, 1e-3, model.n)
        np.testing.assert_allclose(
            again.positions(data.q, x), model.positions(data.q, x), atol=1e-15
        )


def test_repeated_kfold_averages_fold_assignments(ur5):
    import json

    from study.calibration import choice_summary, repeated_kfold

    data = tracker_measurements(ur5, ur5.model, 15, 1e-3, SEED + 7)
    runs = [
        kfold_residuals(ur5, data, FAST_SETTINGS, CANDIDATES["frame+tool"], 5, s) for s in (3, 4)
    ]
    both = repeated_kfold(ur5, data, FAST_SETTINGS, CANDIDATES["frame+tool"], 5, 3, repeats=2)
    # every row is held out once per run: the repeated figure pools the runs' figures
    assert runs[0]["rms_mm"] != runs[1]["rms_mm"]
    pooled = math.sqrt((runs[0]["rms_mm"] ** 2 + runs[1]["rms_mm"] ** 2) / 2)
    assert math.isclose(both["rms_mm"], pooled)
    choice = choose_model(ur5, data, ["nominal", "frame+tool"], k=5, seed=3, repeats=2)
    assert choice["chosen"] == "frame+tool" and choice["repeats"] == 2
    summary = choice_summary(choice)
    assert set(summary["parameters"]) == set(choice["model"].names)
    json.dumps(summary)


def test_held_out_rows_do_not_touch_the_fit(ur5, tmp_path):
    """Moving the held-out rows' points leaves parameters.json (the Kabsch start, x) as it was."""
    import json

    from helpers import run_cli

    from study.calibration import split_rows
    from study.export import format_measurements

    data = tracker_measurements(ur5, ur5.model, 20, 1e-4, SEED + 8)
    _, held = split_rows(len(data), 0.3, SEED)
    moved = data.positions_m.copy()
    moved[held] += np.random.default_rng(SEED).normal(0.0, 0.05, (len(held), 3))
    texts = []
    for k, positions in enumerate((data.positions_m, moved)):
        csv = tmp_path / f"m{k}.csv"
        csv.write_text(format_measurements(Measurements.from_arrays(data.q, positions)))
        out = tmp_path / f"cal{k}"
        args = ["calibrate", "--robot", "ur5", "--measurements", str(csv), "--out", str(out)]
        args += ["--model", "auto", "--measurement-frame", "unknown", "--tool-point", "unknown"]
        args += ["--method", "lm", "--cv", "0", "--cv-repeats", "1", "--holdout", "0.3"]
        run_cli([*args, "--seed", str(SEED), "--quiet"], tmp_path, check=True)
        texts.append((out / "parameters.json").read_bytes())
        report = json.loads((out / "report.json").read_text())
        assert report["measurements"]["holdout_rows"] == len(held)
    assert texts[0] == texts[1]
