"""Identification: recovery in the identifiable subspace, fitness functions, outliers, outputs."""

import json

import numpy as np
import pinocchio as pin
import pytest
from helpers import fresh_rms_mm, simulate

from study.calibration import CalibrationSettings, GASettings, calibrate
from study.calibration._fitness import _fitness_function
from study.errors import IdentificationError
from study.export import load_calibration, output_folder, write_calibration
from study.measurements import Measurements
from study.models import Parameterization, build_model

NOISE_M = 2e-5
POSITION_TOL_M = 1e-9


def lm(**kw):
    return CalibrationSettings(method="lm", **kw)


def test_lm_recovers_offsets_in_the_identifiable_subspace(robot):
    measurements, truth, _ = simulate(robot, poses=60, noise_m=0.0, seed=2)
    result = calibrate(robot, measurements, lm(loss="linear"), progress=False)
    assert result.identifiability.rank == 19
    # what the data can see is recovered exactly: positions of the true robot everywhere
    assert fresh_rms_mm(robot, truth, result) < 1e-3  # second-order effects of the unseen offsets
    # identifiable offsets that are not in any unseen combination are the true ones
    involved = {name for combo in result.identifiability.null_combinations for name in combo}
    names = result.model.names
    clean = [i for i in np.flatnonzero(result.identified) if names[i] not in involved]
    np.testing.assert_allclose(result.x[clean], truth.offsets.to_vector()[clean], atol=2e-6)
    assert np.all(result.x[~result.identified] == 0)


@pytest.mark.parametrize("method", ["ga+lm", "lm"])
def test_noisy_fit_reaches_the_noise_floor(robot, method):
    measurements, truth, _ = simulate(robot, poses=50, noise_m=NOISE_M, seed=3)
    result = calibrate(
        robot, measurements, CalibrationSettings(method=method, holdout=0.2), progress=False
    )
    assert fresh_rms_mm(robot, truth, result) < 0.03
    assert result.residuals["train"]["before"]["rms_mm"] > 1.0
    assert result.noise_mm == pytest.approx(NOISE_M * 1e3, rel=0.35)


def test_ga_alone_gets_below_a_tenth_of_a_millimetre(robot):
    measurements, truth, _ = simulate(robot, poses=50, noise_m=NOISE_M, seed=4)
    result = calibrate(robot, measurements, CalibrationSettings(method="ga"), progress=False)
    assert fresh_rms_mm(robot, truth, result) < 0.1
    assert result.ga.generations <= 300 and result.lm is None


def test_complete_model_reaches_noise_floor_on_a_real_ur5(robot):
    measurements, truth, _ = simulate(
        robot, "factory:foodbanana", poses=50, noise_m=NOISE_M, seed=5
    )
    dh = calibrate(robot, measurements, lm(), progress=False)
    complete = calibrate(
        robot,
        measurements,
        lm(),
        model=build_model(robot, measurements, "complete"),
        progress=False,
    )
    assert complete.identifiability.rank == 25
    assert fresh_rms_mm(robot, truth, complete) < 0.03
    assert fresh_rms_mm(robot, truth, dh) > 0.2  # joints 2-4 tilt: no small D-H offsets express it


def test_unknown_measurement_frame_and_marker(robot):
    measurements, truth, _ = simulate(robot, "factory:tungkw", poses=50, noise_m=NOISE_M, seed=6)
    frame = np.eye(4)
    frame[:3, :3] = pin.rpy.rpyToMatrix(0.1, -0.2, 2.0)
    frame[:3, 3] = [2.0, -1.0, 0.5]
    marker = np.array([0.03, -0.02, 0.08])
    q = measurements.q
    true_points = truth.tool_pose(q)[:, :3, :3] @ marker + truth.tool_position(q)
    seen = (
        true_points @ frame[:3, :3].T
        + frame[:3, 3]
        + np.random.default_rng(0).normal(0, NOISE_M, true_points.shape)
    )
    device = Measurements.from_arrays(q, seen, source="<device>")
    model = build_model(robot, device, "complete", "unknown", "unknown")
    result = calibrate(robot, device, lm(), model=model, progress=False)
    assert result.residuals["train"]["after"]["rms_mm"] < 0.05
    # the frame alone is not identifiable (joint 1's error moves the same way), the points are
    fresh = robot.sample_configurations(200, np.random.default_rng(1))
    expected = (truth.tool_pose(fresh)[:, :3, :3] @ marker + truth.tool_position(fresh)) @ frame[
        :3, :3
    ].T + frame[:3, 3]
    error_mm = np.linalg.norm(model.positions(fresh, result.x) - expected, axis=1) * 1e3
    assert np.sqrt(np.mean(error_mm**2)) < 0.03
    assert any(name.startswith("frame_") for name in result.identifiability.unidentifiable)


def test_robust_loss_lists_the_outliers(robot):
    measurements, truth, outliers = simulate(
        robot, "factory:tungkw", poses=60, noise_m=NOISE_M, seed=7, outlier_fraction=0.05
    )
    model = build_model(robot, measurements, "complete")
    robust = calibrate(robot, measurements, lm(), model=model, progress=False)
    plain = calibrate(robot, measurements, lm(loss="linear"), model=model, progress=False)
    assert sorted(robust.outlier_rows) == sorted(measurements.rows[outliers].tolist())
    assert fresh_rms_mm(robot, truth, robust) < 0.03 < fresh_rms_mm(robot, truth, plain)


def test_paper_fitness_is_relative_and_refuses_zero_coordinates(robot):
    measurements, _, _ = simulate(robot, poses=10, noise_m=0.0, seed=8)
    model = Parameterization(robot, "dh")
    sigma = np.ones(24) * 1e-3
    index = np.arange(24)
    paper = _fitness_function(
        model,
        measurements.q,
        measurements.positions_m,
        CalibrationSettings(fitness="paper"),
        sigma,
        index,
    )
    absolute = _fitness_function(
        model, measurements.q, measurements.positions_m, CalibrationSettings(), sigma, index
    )
    z = np.zeros((1, 24))
    assert paper(z)[0] > 0 and absolute(z)[0] > 0
    expected = np.sum(
        np.sqrt(
            np.sum(
                (
                    (robot.tool_position(measurements.q) - measurements.positions_m)
                    / measurements.positions_m
                )
                ** 2,
                axis=1,
            )
        )
    )
    assert paper(z)[0] == pytest.approx(expected, rel=1e-9)
    rms = (
        np.sqrt(
            np.mean(
                np.sum(
                    (robot.tool_position(measurements.q) - measurements.positions_m) ** 2, axis=1
                )
            )
        )
        * 1e3
    )
    assert absolute(z)[0] == pytest.approx(rms, rel=1e-9)
    zero_y = measurements.positions_m.copy()
    zero_y[3, 1] = 0.0
    with pytest.raises(IdentificationError, match="divides by measured coordinates"):
        _fitness_function(
            model, measurements.q, zero_y, CalibrationSettings(fitness="paper"), sigma, index
        )


def test_ga_with_paper_fitness_runs(robot):
    measurements, truth, _ = simulate(robot, poses=30, noise_m=NOISE_M, seed=9)
    settings = CalibrationSettings(method="ga", fitness="paper", ga=GASettings(generations=60))
    result = calibrate(robot, measurements, settings, progress=False)
    assert fresh_rms_mm(robot, truth, result) < result.residuals["train"]["before"]["rms_mm"]


def test_same_seed_same_parameters_json(robot, tmp_path):
    measurements, _, _ = simulate(robot, poses=40, noise_m=NOISE_M, seed=10)
    texts = []
    for k in range(2):
        result = calibrate(
            robot, measurements, CalibrationSettings(seed=5, holdout=0.25), progress=False
        )
        with output_folder(tmp_path / f"out{k}") as folder:
            write_calibration(folder, robot, measurements, result)
        texts.append(
            [
                (tmp_path / f"out{k}" / name).read_bytes()
                for name in ("parameters.json", "report.json", "parameters.csv")
            ]
        )
    assert texts[0] == texts[1]
    report = json.loads(texts[0][1])
    assert report["identifiability"]["rank"] == 19 and report["measurements"]["holdout_rows"] == 10


@pytest.mark.parametrize("kind", ["dh", "complete"])
def test_written_urdf_loads_and_reproduces_the_model(robot, tmp_path, kind):
    measurements, _, _ = simulate(robot, "factory:tungkw", poses=40, noise_m=NOISE_M, seed=11)
    result = calibrate(
        robot, measurements, lm(), model=build_model(robot, measurements, kind), progress=False
    )
    with output_folder(tmp_path / "cal") as folder:
        write_calibration(folder, robot, measurements, result)
    urdf = tmp_path / "cal" / "calibrated.urdf"
    model = pin.buildModelFromUrdf(str(urdf))
    assert list(model.names[1:]) == robot.joint_names
    data = model.createData()
    q = robot.sample_configurations(50, np.random.default_rng(0))
    expected = robot.tool_position(q, model=result.model.pinocchio_model(result.x))
    base = model.getFrameId("base")
    for qi, p in zip(q, expected, strict=True):
        pin.framesForwardKinematics(model, data, qi)
        tool = data.oMf[base].actInv(data.oMf[model.getFrameId("tool0")])
        assert np.linalg.norm(tool.translation - p) < POSITION_TOL_M
    geometry = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL)
    assert geometry.ngeoms > 0
    back_robot, back_model, back_x = load_calibration(tmp_path / "cal")
    np.testing.assert_array_equal(back_x, result.x)
    np.testing.assert_allclose(
        back_model.positions(q, back_x), result.model.positions(q, result.x), atol=1e-12
    )


def test_too_few_rows_and_rank_deficient_poses(robot):
    measurements, _, _ = simulate(robot, poses=4, noise_m=NOISE_M, seed=12)
    with pytest.raises(IdentificationError, match="need at least 7 rows"):
        calibrate(robot, measurements, lm(), progress=False)
    same = Measurements.from_arrays(
        np.repeat(measurements.q[:1], 20, axis=0),
        np.repeat(measurements.positions_m[:1], 20, axis=0),
    )
    with pytest.raises(IdentificationError, match="rank-deficient.*cannot see"):
        calibrate(robot, same, lm(), progress=False)


def test_singular_configurations_do_not_produce_nan(robot):
    measurements, truth, _ = simulate(robot, poses=40, noise_m=NOISE_M, seed=13)
    q = measurements.q.copy()
    q[:10, 4] = 0.0  # wrist singularity
    q[10:20, 2] = 0.0  # stretched elbow
    q[20:25, 1:4] = 0.0  # stretched arm
    positions = truth.tool_position(q) + np.random.default_rng(1).normal(0, NOISE_M, (len(q), 3))
    data = Measurements.from_arrays(q, positions)
    for method in ("lm", "ga+lm"):
        result = calibrate(robot, data, CalibrationSettings(method=method), progress=False)
        assert np.all(np.isfinite(result.x))
        assert fresh_rms_mm(robot, truth, result) < 0.05


def test_orientations_make_the_tool_rotation_identifiable(robot, tmp_path):
    from study.cli import main

    data = tmp_path / "m.csv"
    assert (
        main(
            [
                "simulate",
                "--truth",
                "factory:tungkw",
                "--poses",
                "50",
                "--orientation-noise-deg",
                "0.01",
                "--seed",
                "3",
                "--out",
                str(data),
            ]
        )
        == 0
    )
    from study.measurements import read_measurements

    measurements = read_measurements(data, robot=robot)
    assert measurements.quaternions is not None
    model = build_model(robot, measurements, "complete")
    positions_only = calibrate(robot, measurements, lm(), model=model, progress=False)
    with_orientation = calibrate(
        robot, measurements, lm(orientation_weight_mm_per_deg=1.0), model=model, progress=False
    )
    assert positions_only.identifiability.rank == 25
    assert with_orientation.identifiability.rank == 30  # the tool frame's 3 rotations and 2 more
    assert {"tool_rx_rad", "tool_ry_rad"} & {
        model.names[i] for i in np.flatnonzero(with_orientation.identified)
    }
    truth = make_truth_for(robot)
    q = robot.sample_configurations(200, np.random.default_rng(2))
    fitted = robot.tool_pose(q, model=model.pinocchio_model(with_orientation.x))
    true = truth.tool_pose(q)
    angle = [
        np.linalg.norm(pin.log3(a[:3, :3].T @ b[:3, :3])) for a, b in zip(fitted, true, strict=True)
    ]
    assert np.degrees(np.sqrt(np.mean(np.square(angle)))) < 0.01
    assert np.sqrt(np.mean(np.sum((fitted[:, :3, 3] - true[:, :3, 3]) ** 2, axis=1))) < 3e-5
    with pytest.raises(IdentificationError, match="no orientation"):
        no_quaternions = Measurements.from_arrays(measurements.q, measurements.positions_m)
        calibrate(robot, no_quaternions, lm(orientation_weight_mm_per_deg=1.0), progress=False)


def make_truth_for(robot):
    from study.simulation import factory_truth

    return factory_truth(robot, "tungkw")
