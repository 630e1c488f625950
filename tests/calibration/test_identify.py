"""Identification: recovery in the identifiable subspace, fitness functions, outliers, outputs."""

import json
import math

import numpy as np
import pinocchio as pin
import pytest
from helpers import fresh_rms_mm, needs_data, simulate

from study.calibration import CalibrationSettings, calibrate
from study.calibration._fitness import _fitness_function
from study.errors import IdentificationError
from study.export import load_calibration, output_folder, write_calibration
from study.measurements import Measurements
from study.models import Parameterization, build_model

NOISE_M = 2e-5
POSITION_TOL_M = 1e-9
#: A converged least-squares fit's fresh-configuration RMS over its noise floor. The
#: estimation error of p parameters is normal, so the squared RMS over fresh poses drawn
#: like the training ones is about the floor² · χ²_p / p: below 1.5² with probability
#: 0.999 for p = 19 (χ²_19's 0.999 quantile is 43.8 = 2.31·19) and more for p = 25 (52.6).
CONVERGED_RATIO = 1.5
#: A training RMS over its expectation σ·√(3 − p/n): χ²_(3n−p) concentrates; for 3n − p >=
#: 100 coordinates, its 0.999 quantile is below 1.25² times its mean.
TRAIN_RATIO = 1.25
#: The hidden robot of the orientation test, drawn from its own seed (no data files).
ORIENTATION_TRUTH = "factory-like:seed=3"


def floor_mm(p, n, sigma_m=NOISE_M):
    """The fresh-configuration RMS |error| of p parameters fitted on n poses, mm.

    σ·√(p/3n) per axis (the parameters' estimation error seen through the poses), so
    √3 times that for the 3-D error: σ·√(p/n).
    """
    return math.sqrt(3) * sigma_m * math.sqrt(p / (3 * n)) * 1e3


def train_rms_mm(p, n, sigma_m=NOISE_M):
    """The expected training RMS |residual| of p parameters fitted on n poses, mm."""
    return sigma_m * math.sqrt(3 - p / n) * 1e3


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


def test_noisy_fit_reaches_the_noise_floor_and_ga_lm_the_lm_minimum(robot):
    measurements, truth, _ = simulate(robot, poses=50, noise_m=NOISE_M, seed=3)
    lm_only, ga_lm = (
        calibrate(robot, measurements, CalibrationSettings(method=m, holdout=0.2), progress=False)
        for m in ("lm", "ga+lm")
    )
    rows = len(lm_only.train_index)
    floor = floor_mm(lm_only.identifiability.rank, rows)
    assert fresh_rms_mm(robot, truth, lm_only) < CONVERGED_RATIO * floor
    assert lm_only.residuals["train"]["before"]["rms_mm"] > 1.0
    assert lm_only.noise_mm == pytest.approx(NOISE_M * 1e3, rel=0.35)
    # the GA ran, handed over at the basin, and least squares ended at the same minimum
    assert ga_lm.ga is not None and ga_lm.ga.best_fitness < ga_lm.settings.basin_mm
    fitted = lm_only.identified
    np.testing.assert_allclose(
        ga_lm.x[fitted], lm_only.x[fitted], rtol=0, atol=1e-3 * np.min(lm_only.std[fitted])
    )


def test_ga_alone_reaches_the_noise_floor(robot):
    measurements, truth, _ = simulate(robot, poses=50, noise_m=NOISE_M, seed=4)
    result = calibrate(robot, measurements, CalibrationSettings(method="ga"), progress=False)
    # 300 generations end within a small part of the floor of the least-squares minimum
    # (0.82-0.96x the floor on seeds 4, 14, 24), so the converged fit's bound applies
    floor = floor_mm(result.identifiability.rank, len(measurements))
    assert fresh_rms_mm(robot, truth, result) < CONVERGED_RATIO * floor
    assert result.ga.generations <= 300 and result.lm is None


@pytest.mark.parametrize(
    "truth_spec",
    [
        "factory-like:seed=5",
        pytest.param(
            "factory:foodbanana", marks=needs_data("ur_real_calibration_ur5_foodbanana.yaml")
        ),
    ],
)
def test_complete_model_reaches_noise_floor_on_a_real_ur5(robot, truth_spec):
    measurements, truth, _ = simulate(robot, truth_spec, poses=50, noise_m=NOISE_M, seed=5)
    dh = calibrate(robot, measurements, lm(), progress=False)
    complete = calibrate(
        robot,
        measurements,
        lm(),
        model=build_model(robot, measurements, "complete"),
        progress=False,
    )
    assert complete.identifiability.rank == 25
    floor = floor_mm(25, len(measurements))
    assert fresh_rms_mm(robot, truth, complete) < CONVERGED_RATIO * floor
    # joints 2-4 tilt: no small D-H offsets express it. A D-H fit that could express the
    # truth would stay below CONVERGED_RATIO times its own floor (p = 19, probability 0.999);
    # it stays above twice that (a drawn factory-like truth tilts them less than foodbanana)
    dh_floor = floor_mm(dh.identifiability.rank, len(measurements))
    assert fresh_rms_mm(robot, truth, dh) > 2 * CONVERGED_RATIO * dh_floor


def test_unknown_measurement_frame_and_marker(robot):
    measurements, truth, _ = simulate(
        robot, "factory-like:seed=6", poses=50, noise_m=NOISE_M, seed=6
    )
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
    p, n = result.identifiability.rank, len(device)
    assert result.residuals["train"]["after"]["rms_mm"] < TRAIN_RATIO * train_rms_mm(p, n)
    # the frame alone is not identifiable (joint 1's error moves the same way), the points are
    fresh = robot.sample_configurations(200, np.random.default_rng(1))
    expected = (truth.tool_pose(fresh)[:, :3, :3] @ marker + truth.tool_position(fresh)) @ frame[
        :3, :3
    ].T + frame[:3, 3]
    error_mm = np.linalg.norm(model.positions(fresh, result.x) - expected, axis=1) * 1e3
    assert np.sqrt(np.mean(error_mm**2)) < CONVERGED_RATIO * floor_mm(p, n)
    assert any(name.startswith("frame_") for name in result.identifiability.unidentifiable)


def test_robust_loss_lists_the_outliers(robot):
    measurements, truth, outliers = simulate(
        robot, "factory-like:seed=7", poses=60, noise_m=NOISE_M, seed=7, outlier_fraction=0.05
    )
    model = build_model(robot, measurements, "complete")
    robust = calibrate(robot, measurements, lm(), model=model, progress=False)
    plain = calibrate(robot, measurements, lm(loss="linear"), model=model, progress=False)
    assert sorted(robust.outlier_rows) == sorted(measurements.rows[outliers].tolist())
    floor = floor_mm(robust.identifiability.rank, len(measurements) - len(outliers))
    assert fresh_rms_mm(robot, truth, robust) < CONVERGED_RATIO * floor
    assert fresh_rms_mm(robot, truth, plain) > 10 * floor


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
    for tiny in (0.0, 1e-7):  # 1e-7 m: a millionth of the cell's coordinates, so refused
        zero_y = measurements.positions_m.copy()
        zero_y[3, 1] = tiny
        with pytest.raises(IdentificationError, match="divides by measured coordinates"):
            _fitness_function(
                model, measurements.q, zero_y, CalibrationSettings(fitness="paper"), sigma, index
            )
    # the guard is relative: the same cell in a thousandth of the size is accepted
    small_cell = measurements.positions_m * 1e-3
    settings = CalibrationSettings(fitness="paper")
    assert _fitness_function(model, measurements.q, small_cell, settings, sigma, index)(z)[0] > 0


def test_ga_with_paper_fitness_gets_near_the_fitness_of_the_truth(robot):
    measurements, truth, _ = simulate(robot, poses=30, noise_m=NOISE_M, seed=9)
    settings = CalibrationSettings(method="ga", fitness="paper")
    result = calibrate(robot, measurements, settings, progress=False)
    # the floor of eq. 6: its value at the true robot, where only the noise is left. The
    # fitness is a sum of norms, not squares, and the GA does not converge on it in 300
    # generations (1.22-1.45x the truth's on seeds 9, 19, 29; 3-6x after 60 generations)
    relative = (truth.tool_position(measurements.q) - measurements.positions_m) / (
        measurements.positions_m
    )
    at_truth = float(np.sum(np.linalg.norm(relative, axis=1)))
    assert result.ga.best_fitness < 2.0 * at_truth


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
    measurements, _, _ = simulate(robot, "factory-like:seed=11", poses=40, noise_m=NOISE_M, seed=11)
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
        # 25 of the 40 poses are singular and see fewer directions: the floor of 40
        # poses is optimistic for them (up to 1.48x it on seeds 20-29), hence 2x
        floor = floor_mm(result.identifiability.rank, len(data))
        assert fresh_rms_mm(robot, truth, result) < 2.0 * floor


def test_orientations_make_the_tool_rotation_identifiable(robot, tmp_path):
    from study.cli import main

    data = tmp_path / "m.csv"
    assert (
        main(
            [
                "simulate",
                "--truth",
                ORIENTATION_TRUTH,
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
    from study.simulation import make_truth

    return make_truth(robot, ORIENTATION_TRUTH, np.random.default_rng(0))


def test_kabsch_refuses_points_that_do_not_fix_a_rotation(robot):
    from study.models import kabsch

    points = np.random.default_rng(0).normal(size=(10, 3))
    line = np.outer(np.linspace(0.0, 1.0, 10), [0.3, -0.2, 0.5])
    for bad, what in (
        (points[[0, 1, 0, 1]], "are only 2 distinct points"),
        (line, "lie on one line"),
    ):
        with pytest.raises(IdentificationError, match=what):
            kabsch(bad, points[: len(bad)])
        with pytest.raises(IdentificationError, match=f"measured points {what}"):
            kabsch(points[: len(bad)], bad)
    measurements, _, _ = simulate(robot, poses=2, noise_m=NOISE_M, seed=14)
    twice = Measurements.from_arrays(
        np.repeat(measurements.q, 5, axis=0), np.repeat(measurements.positions_m, 5, axis=0)
    )
    with pytest.raises(IdentificationError, match="<memory>: .*Kabsch"):
        build_model(robot, twice, "dh", "unknown", "unknown")


def test_no_degree_of_freedom_reports_nan_noise(robot, tmp_path):
    """frame+tool (9 parameters) on 3 rows: 9 coordinates, the fit exact, the noise unknown."""
    from study.models import CANDIDATES

    measurements, _, _ = simulate(robot, poses=3, noise_m=1e-4, seed=15)
    model = CANDIDATES["frame+tool"](robot, measurements)
    result = calibrate(robot, measurements, lm(), model=model, progress=False)
    assert result.identifiability.rank == 9 and math.isnan(result.noise_mm)
    assert np.all(np.isnan(result.std))
    with output_folder(tmp_path / "cal") as folder:
        report = write_calibration(folder, robot, measurements, result)
    assert report["noise_mm_per_axis_estimated"] is None
    assert any("no degree of freedom" in note for note in report["notes"])
    assert all(p["std"] is None for p in report_parameters(tmp_path / "cal"))
    assert "estimated device noise NaN" in (tmp_path / "cal" / "report.md").read_text()


def report_parameters(folder):
    return json.loads((folder / "parameters.json").read_text())["parameters"]


def test_least_squares_at_its_evaluation_limit_says_so(robot, tmp_path, monkeypatch, capsys):
    from study.calibration import _robust
    from study.cli import main

    measurements, _, _ = simulate(robot, poses=30, noise_m=NOISE_M, seed=16)
    data = tmp_path / "m.csv"
    from study.export import format_measurements

    data.write_text(format_measurements(measurements))
    monkeypatch.setattr(_robust, "MAX_NFEV", 2)
    out = tmp_path / "cal"
    args = ["calibrate", "--robot", "ur5", "--measurements", str(data), "--out", str(out)]
    assert main([*args, "--method", "lm", "--cv", "0", "--quiet"]) == 0
    warning = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert warning == [
        "study calibrate: warning: least squares stopped at its limit of 2 evaluations "
        "before converging (see report.md)"
    ]
    report = json.loads((out / "report.json").read_text())
    assert report["least_squares"]["status"] == 0
    assert any("stopped at its limit of 2 evaluations" in note for note in report["notes"])


def test_outliers_are_judged_per_residual_kind_with_orientations(robot):
    """Rotation entries 100x quieter than the points: one MAD over both would flag every row."""
    from study.simulation import MeasuringDevice, make_truth

    rng = np.random.default_rng(17)
    truth = make_truth(robot, "factory-like", rng)
    q = robot.sample_configurations(60, rng)
    device = MeasuringDevice(noise_m=NOISE_M, orientation_noise_rad=math.radians(2e-4))
    positions, rotations, _ = device.measure(truth.tool_pose(q), rng)
    positions[[0, 1, 2]] += 5e-3  # gross position errors
    for k in (3, 4, 5):  # gross rotation errors of 0.5 degree about x
        rotations[k] = rotations[k] @ pin.exp3(np.array([math.radians(0.5), 0.0, 0.0]))
    quaternions = np.array([pin.Quaternion(r).coeffs()[[3, 0, 1, 2]] for r in rotations])
    data = Measurements.from_arrays(q, positions, quaternions)
    model = build_model(robot, data, "complete")
    result = calibrate(robot, data, lm(orientation_weight_mm_per_deg=1.0), model=model)
    assert sorted(result.outlier_rows) == data.rows[:6].tolist()
    assert result.lm["robust_scale_rotation_mm"] < 0.1 * result.lm["robust_scale_mm"]


def _half_turn_cell(robot, seed):
    """Measurements of a UR5 whose joint-1 zero is off by 180° (a motor re-zeroed wrong)."""
    from study.kinematics import DHOffsets
    from study.simulation import MeasuringDevice, TrueRobot

    vector = np.zeros(24)
    vector[12] = math.pi  # d_theta_rad[0]
    offsets = DHOffsets.from_vector(vector)
    truth = TrueRobot(robot, robot.model_with_offsets(offsets), "joint 1 off by 180°", offsets)
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(50, rng)
    positions, _, _ = MeasuringDevice(noise_m=NOISE_M).measure(truth.tool_pose(q), rng)
    return Measurements.from_arrays(q, positions), truth


def test_the_ga_finds_the_half_turn_that_least_squares_from_nominal_misses(robot):
    """The GA's job in ga+lm (benchmarks/bench_basin.py): a joint zero off by 180°.

    Least squares from nominal sits on the saddle of the half turn and stays there for
    some draws; the GA, searching joint zeros over ±π, hands it the right basin.
    """
    lm_ratios, ga_lm_ratios = [], []
    for seed in range(3):
        data, truth = _half_turn_cell(robot, seed)
        model = build_model(robot, data, "complete")
        for method, ratios in (("lm", lm_ratios), ("ga+lm", ga_lm_ratios)):
            settings = CalibrationSettings(method=method, loss="linear", seed=seed)
            result = calibrate(robot, data, settings, model=model, progress=False)
            floor = floor_mm(int(result.identified.sum()), 50)
            ratios.append(fresh_rms_mm(robot, truth, result) / floor)
    assert max(lm_ratios) > 100, lm_ratios  # the case is hard: lm from nominal fails in one
    assert max(ga_lm_ratios) <= CONVERGED_RATIO, ga_lm_ratios
