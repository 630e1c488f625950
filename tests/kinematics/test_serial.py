"""Any serial arm from its URDF: the TIAGo's chain, its models, a simulated and a real fit."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import REPO, data_file

from study import load_robot
from study.calibration import CalibrationSettings, calibrate, model_for
from study.measurements import Measurements, read_measurements
from study.models import KinematicModel, serial_model

LM = CalibrationSettings(method="lm", loss="linear")
TRAINING = "figaroh_tiago_mocap_training_2021-11-30.csv"
VALIDATION = "figaroh_tiago_mocap_validation_2021-11-26.csv"


@pytest.fixture(scope="module")
def tiago():
    return load_robot("tiago")


def test_chain_is_the_urdf_with_the_rest_locked(tiago):
    import example_robot_data

    full = example_robot_data.load("tiago_no_hand").model
    assert tiago.n_joints == 8 and tiago.joint_kinds[0] == "prismatic"
    q = tiago.sample_configurations(5, np.random.default_rng(0))
    data = full.createData()
    tool = full.getFrameId("wrist_ft_tool_link")
    for qi, pose in zip(q, tiago.tool_pose(q), strict=True):
        q_full = pin.neutral(full)
        for name, value in zip(tiago.joint_names, qi, strict=True):
            q_full[full.joints[full.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(full, data, q_full)
        assert np.allclose(data.oMf[tool].homogeneous, tiago.base_in_world @ pose, atol=1e-12)


def test_model_at_zero_is_pinocchio_and_its_links_rebuild_it(tiago):
    q = tiago.sample_configurations(6, np.random.default_rng(1))
    model = serial_model(
        tiago,
        Measurements.from_arrays(q, tiago.tool_position(q)),
        "complete",
        "known",
        "known",
        1.0,
    )
    assert isinstance(model, KinematicModel)
    assert np.allclose(model.positions(q, np.zeros(model.n)), tiago.tool_position(q), atol=1e-12)
    x = np.random.default_rng(2).normal(0, 1e-3, model.n)
    rebuilt = tiago.tool_position(q, model.pinocchio_model(x))
    assert np.allclose(model.positions(q, x), rebuilt, atol=1e-12)
    assert np.allclose(model.batch(q)(x[None])[0], rebuilt, atol=1e-12)
    step = 1e-7 * np.eye(model.n)[10]
    numeric = (model.positions(q, x + step) - model.positions(q, x - step)) / 2e-7
    assert np.allclose(model.jacobians(q, x)[:, :, 10], numeric, atol=1e-6)


def test_simulated_offsets_and_marker_are_recovered(tiago):
    rng = np.random.default_rng(3)
    q = tiago.sample_configurations(60, rng)
    truth = serial_model(
        tiago, Measurements.from_arrays(q, tiago.tool_position(q)), "offsets", "known", "unknown"
    )
    x_true = np.concatenate([rng.normal(0, 0.01, 8), [0.05, -0.02, 0.1]])
    noise = 1e-5
    points = truth.positions(q, x_true) + rng.normal(0, noise, (60, 3))
    data = Measurements.from_arrays(q, points)
    model, _ = model_for(tiago, data, "offsets", "known", "unknown")
    result = calibrate(tiago, data, LM, model=model, progress=False)
    after_m = result.residuals["train"]["after"]["rms_mm"] * 1e-3
    assert after_m < 2 * noise * np.sqrt(3)  # |error| at the noise floor, sigma·√3
    seen = result.identified
    assert seen.sum() >= 9  # the marker, and offsets the frame does not absorb
    assert np.all(np.abs(result.x - x_true)[seen] < 5 * result.std[seen])


def test_measurement_columns_by_urdf_name_q1_to_q8(tiago):
    data = read_measurements(
        data_file(TRAINING), mapping="figaroh_tiago", robot=tiago, frame="device"
    )
    assert data.q.shape == (37, 8) and data.positions_m.shape == (37, 3)


@pytest.mark.parametrize(
    ("name", "train_mm", "validation_mm"),
    [("registration", 3.36, 4.44), ("offsets", 2.88, 4.13), ("complete", 1.64, 3.07)],
)
def test_figaroh_levels_on_the_frozen_protocol(tiago, name, train_mm, validation_mm):
    training = read_measurements(
        data_file(TRAINING), mapping="figaroh_tiago", robot=tiago, frame="device"
    )
    validation = read_measurements(
        data_file(VALIDATION), mapping="figaroh_tiago", robot=tiago, frame="device"
    )
    model, _ = model_for(tiago, training, name, "unknown", "unknown")
    result = calibrate(tiago, training, LM, model=model, progress=False)

    def rms(d):
        return (
            np.sqrt(np.mean(np.sum((model.positions(d.q, result.x) - d.positions_m) ** 2, axis=1)))
            * 1e3
        )

    assert rms(training) == pytest.approx(train_mm, abs=0.01)
    assert rms(validation) == pytest.approx(validation_mm, abs=0.01)


def test_prismatic_joint_limit_message_says_metres(tiago, tmp_path):
    import csv

    from study.errors import MeasurementError

    rows = list(csv.reader(data_file(TRAINING).open(encoding="utf-8")))
    torso = rows[0].index("torso_lift_joint")
    rows[1][torso] = str(float(rows[1][torso]) * 1e3)  # the torso in mm
    path = tmp_path / "torso_mm.csv"
    with path.open("w", newline="", encoding="utf-8") as handle:
        csv.writer(handle).writerows(rows)
    with pytest.raises(MeasurementError) as error:
        read_measurements(path, mapping="figaroh_tiago", robot=tiago, frame="device")
    message = str(error.value)
    assert "m of tiago's prismatic joint 'torso_lift_joint'" in message
    assert "looks like millimetres? expected m" in message and " rad" not in message


def test_map_fit_report_says_what_the_prior_does(tiago):
    from study.export import verdict

    q = tiago.sample_configurations(30, np.random.default_rng(4))
    data = Measurements.from_arrays(q, tiago.tool_position(q))
    model = serial_model(tiago, data, "complete", "known", "unknown", 1.0)
    result = calibrate(tiago, data, LM, model=model, progress=False)
    first = verdict(result)[0]
    assert first.startswith("a Gaussian prior (σ = 1 mm and 1 mrad")
    assert "effective parameters" in first and "not identifiable" not in first


def test_a_payload_table_gives_the_centre_of_mass(tmp_path):
    text = (REPO / "robots" / "tiago.toml").read_text(encoding="utf-8")
    path = tmp_path / "tiago_payload.toml"
    path.write_text(text + "\n[payload]\ncom_in_tool_mm = [0.0, 0.0, 80.0]\n", encoding="utf-8")
    assert np.allclose(load_robot(path).spec.payload_com_in_tool_m, [0.0, 0.0, 0.08])
    assert load_robot("tiago").spec.payload_com_in_tool_m is None
