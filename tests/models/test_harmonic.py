"""Joint-angle harmonics as a model wrapper: Jacobian, round trip, recovery of a known truth."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import position_jacobian_fd, run_cli

from study import load_robot
from study.calibration import MAP_NOISE_M, CalibrationSettings, calibrate
from study.export import write_measurements
from study.measurements import Measurements
from study.models import (
    CANDIDATES,
    MEMBERS,
    CompliantModel,
    HarmonicModel,
    KinematicModel,
    Parameterization,
    model_from_description,
    serial_candidates,
    with_payload,
)
from study.models._harmonic import HARMONIC_PRIOR, JOINT_STEP, exact_joint_jacobians

NOISE_M = 2e-5
POSES = 150


@pytest.fixture(scope="module")
def robot():
    return load_robot("ur5")


def _truth(robot, seed=0):
    """A complete-model UR5 whose joints 1-5 carry 0.5 mrad harmonics, k = 1, 2."""
    model = HarmonicModel(Parameterization(robot, "complete"), 2)
    rng = np.random.default_rng(seed)
    x = np.zeros(model.n)
    x[: model.n_base] = rng.normal(0, 2e-4, model.n_base)
    amplitudes = rng.normal(0, 5e-4, (6, 4))
    amplitudes[5] = 0.0  # joint 6 turns the tool point about itself: unseen
    x[model.n_base :] = amplitudes.ravel()
    return model, x


def _measured(robot, model, x, poses, seed):
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(poses, rng)
    points = model.positions(q, x) + rng.normal(0, NOISE_M, (poses, 3))
    return Measurements.from_arrays(q, points, source="<harmonic truth>")


def test_members_and_jacobian(robot):
    model, x = _truth(robot)
    assert isinstance(model, KinematicModel) and all(hasattr(model, m) for m in MEMBERS)
    q = robot.sample_configurations(4, np.random.default_rng(1))
    numeric = position_jacobian_fd(model, q, x)
    assert np.abs(model.jacobians(q, x) - numeric).max() < 1e-6


#: Central differences of step h on points ~1 m from the base err by about eps·1 m / h
#: ≈ 2e-10 m/rad (rounding; the truncation, h²/6 times the third derivative, is below
#: 1e-12): 50 times that.
CENTRAL_FLOOR = 50 * 2.2e-16 / JOINT_STEP


@pytest.mark.parametrize(
    "robot_name, candidate",
    [
        ("ur5", "complete+frame+tool"),
        ("ur5", "dh+frame+tool"),
        ("ur5", "theta+frame+tool"),
        ("tiago", "offsets"),
        ("tiago", "complete+map1"),
    ],
)
def test_exact_joint_jacobians_match_central_differences(robot_name, candidate):
    """The family's exact ∂P/∂q (CasADi) is the central differences' within their error."""
    arm = load_robot(robot_name)
    rng = np.random.default_rng(3)
    q = arm.sample_configurations(40, rng)
    data = Measurements.from_arrays(q, arm.tool_position(q) + [0.5, 0.2, 0.1])
    factories = CANDIDATES if robot_name == "ur5" else serial_candidates(arm)
    base = factories[candidate](arm, data)
    model = HarmonicModel(base, 2)
    assert exact_joint_jacobians(base) is not None
    x = rng.normal(0, 1e-3, model.n)
    moved, xb = model.shifted(q, x), x[: model.n_base]
    exact = model.joint_jacobians(moved, xb)
    central = model.central_joint_jacobians(moved, xb)
    assert np.abs(exact - central).max() < CENTRAL_FLOOR
    assert np.abs(exact).max() > 0.1  # a joint's lever: tenths of a metre per radian
    # the parameter columns are the wrapped model's own, the harmonics' from ∂P/∂q
    jacobian = model.jacobians(q, x)
    assert np.abs(jacobian[:, :, : model.n_base] - base.jacobians(moved, xb)).max() < 1e-14
    basis = model._basis(q)
    harmonic = (central[:, :, :, None] * basis[:, None]).reshape(len(q), 3, -1)
    assert np.abs(jacobian[:, :, model.n_base :] - harmonic).max() < CENTRAL_FLOOR


def test_other_wrapped_models_keep_central_differences(robot):
    """A wrapped model outside the family's types (a compliant one) has no exact ∂P/∂q."""
    compliant = CompliantModel(Parameterization(robot, "complete"))
    assert exact_joint_jacobians(compliant) is None
    model = HarmonicModel(compliant, 1)
    q = with_payload(robot.sample_configurations(5, np.random.default_rng(4)), 0.0)
    xb = np.zeros(model.n_base)
    assert np.array_equal(model.joint_jacobians(q, xb), model.central_joint_jacobians(q, xb))


def test_description_round_trip(robot):
    model, x = _truth(robot)
    for built in (model, CompliantModel(model)):
        again = model_from_description(robot, built.describe())
        assert again.names == built.names
        q = robot.sample_configurations(3, np.random.default_rng(2))
        xx = np.r_[x, np.zeros(built.n - model.n)]
        assert np.abs(again.positions(q, xx) - built.positions(q, xx)).max() < 1e-15


def test_known_harmonics_recovered_within_their_floor(robot):
    truth, x_true = _truth(robot)
    data = _measured(robot, truth, x_true, POSES, seed=3)
    settings = CalibrationSettings(method="lm", loss="linear")
    result = calibrate(
        robot,
        data,
        settings,
        model=HarmonicModel(Parameterization(robot, "complete"), 2),
        progress=False,
    )
    harmonic = np.arange(truth.n_base, truth.n)
    seen = harmonic[result.identified[harmonic]]
    assert len(seen) >= 16  # joints 1-5 (joint 1's first harmonic may overlap the frame)
    # the amplitudes carry HARMONIC_PRIOR: the estimator's mean is the noise-free fit's
    # (the truth shrunk where the rows see it weakly), its spread the posterior std
    clean = Measurements.from_arrays(data.q, truth.positions(data.q, x_true), source="<clean>")
    mean = calibrate(robot, clean, settings, model=result.model, progress=False).x
    z = (result.x[seen] - mean[seen]) / result.std[seen]
    assert np.all(np.abs(z) < 5), z
    # ... shrunk by about w²/(information + w²), w = MAP_NOISE_M / HARMONIC_PRIOR: under 5 %
    # of the amplitudes' size where the rows' information (σ/std)² is over 20 w² (the
    # shoulder's and elbow's); the wrist's, seen less, are shrunk more (up to half)
    information = (NOISE_M / result.std[seen]) ** 2
    strong = information > 20 * (MAP_NOISE_M / HARMONIC_PRIOR) ** 2
    assert strong.sum() >= 8
    shrunk = np.abs(mean[seen] - x_true[seen])[strong]
    size = np.sqrt(np.mean(np.square(x_true[seen])))
    assert np.all(shrunk < 0.05 * size), shrunk / size


def test_the_prior_keeps_harmonics_from_extrapolating(robot):
    """Rows in a narrow range, a rigid truth: free K = 4 amplitudes cancel, the prior holds them.

    Beyond the training range, the fit's 3-D error stays within a few σ·√3 (there the
    prediction is not below the noise: measured 2.2 σ√3, the amplitudes ≤ 0.83 mrad);
    without the prior (``term_prior_weights`` None) it is 9.5 σ√3, amplitudes 774 mrad.
    """
    rng = np.random.default_rng(0)
    rigid = Parameterization(robot, "complete")
    x_true = rng.normal(0, 2e-4, rigid.n)
    mid = np.array([0.3, -1.2, 1.4, -1.5, -1.5, 0.4])

    def draw(n, inner, outer):
        return mid + rng.uniform(inner, outer, (n, 6)) * rng.choice([-1, 1], (n, 6))

    q_in, q_out = draw(300, 0.0, 0.6), draw(200, 0.6, 0.9)
    points = rigid.positions(q_in, x_true) + rng.normal(0, NOISE_M, (300, 3))
    model = HarmonicModel(Parameterization(robot, "complete"), 4)
    result = calibrate(
        robot,
        Measurements.from_arrays(q_in, points, source="<narrow>"),
        CalibrationSettings(method="lm", loss="linear"),
        model=model,
        progress=False,
    )
    error = model.positions(q_out, result.x) - rigid.positions(q_out, x_true)
    assert np.sqrt(np.mean(np.sum(error**2, axis=1))) < 4 * NOISE_M * np.sqrt(3)
    assert np.abs(result.x[model.n_base :]).max() < HARMONIC_PRIOR


def test_cli_calibrate_predict_compensate(robot, tmp_path):
    truth, x_true = _truth(robot)
    write_measurements(tmp_path / "train.csv", _measured(robot, truth, x_true, POSES, seed=4))
    write_measurements(tmp_path / "fresh.csv", _measured(robot, truth, x_true, 100, seed=5))
    for name, extra in (("plain", []), ("harm", ["--harmonics", "2"])):
        args = ["calibrate", "--measurements", "train.csv", "--model", "complete", "--method", "lm"]
        done = run_cli([*args, *extra, "--cv", "0", "--out", name], tmp_path, True)
        label = "complete+harmonics2" if extra else "complete"
        assert f"from {POSES} rows ({label}, lm)" in done.stdout.splitlines()[0]
        run_cli(
            [
                "predict",
                "--calibration",
                name,
                "--measurements",
                "fresh.csv",
                "--out",
                f"{name}.csv",
            ],
            tmp_path,
            True,
        )
    errors = {
        name: np.loadtxt(tmp_path / f"{name}.csv", delimiter=",", skiprows=1, usecols=4)
        for name in ("plain", "harm")
    }
    floor_mm = NOISE_M * 1e3 * np.sqrt(3)
    # the harmonic fit reaches the noise floor on fresh rows; the plain one does not
    assert np.sqrt(np.mean(errors["harm"] ** 2)) < 1.5 * floor_mm
    assert np.sqrt(np.mean(errors["plain"] ** 2)) > 3 * floor_mm
    parameters = json.loads((tmp_path / "harm" / "parameters.json").read_text())
    assert parameters["model"]["harmonics"] == {"order": 2, "joints": 6}
    # what the user reads names the harmonics, not only the family
    page = (tmp_path / "harm" / "report.md").read_text(encoding="utf-8")
    assert "- model: complete+harmonics2 (" in page
    report = json.loads((tmp_path / "harm" / "report.json").read_text())
    assert report["least_squares"]["term_prior_noise_m"] > 0  # the prior's weight, recorded
    done = run_cli(
        ["compensate", "--calibration", "harm", "--target", "0.4,0.1,0.3"], tmp_path, True
    )
    answer = json.loads(done.stdout)
    q = np.array(answer["q_calibrated_rad"])
    reached = truth.positions(q[None], x_true)[0]
    assert np.linalg.norm(reached - [0.4, 0.1, 0.3]) < 5 * floor_mm * 1e-3
