"""Joint compliance under payload: gravity by Pinocchio, the compliant model, its fit.

Bounds are multiples of the physical floor: the noise σ per axis and the prediction
floor σ·√(p/(3n)) per axis of p fitted parameters on n poses.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import position_jacobian_fd

from study import load_robot
from study.calibration import (
    CalibrationSettings,
    calibrate,
    calibrate_compliant,
    compliance_summary,
    model_inputs,
)
from study.compensation import compensate, tool_down_pose
from study.errors import ConfigError, MeasurementError
from study.kinematics import GravityModel
from study.measurements import Measurements
from study.models import CompliantModel, Parameterization, split_payload, with_payload
from study.simulation import MeasuringDevice, draw_payloads, make_truth, payload_range

#: The issue's compliant UR5: shoulder 1e5 Nm/rad, elbow 5e4, wrists 1e4 (joint 1 rigid).
COMPLIANCE = np.array([0.0, 1e-5, 2e-5, 1e-4, 1e-4, 1e-4])
NOISE_M = 2e-5


@pytest.fixture(scope="module")
def robot():
    return load_robot("ur5")


def cell(robot, compliance, poses, seed, noise_m=NOISE_M, truth_seed=1):
    """Measurements of a factory-like UR5 with ``compliance``, payloads 0-5 kg; the truth."""
    truth = make_truth(robot, f"factory-like:seed={truth_seed}", np.random.default_rng(0))
    if compliance is not None:
        truth = truth.with_compliance(compliance)
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(poses, rng)
    payload = draw_payloads((0.0, 5.0), poses, rng)
    positions, _, _ = MeasuringDevice(noise_m=noise_m).measure(truth.tool_pose(q, payload), rng)
    return Measurements.from_arrays(q, positions, payload_kg=payload), truth


# --- gravity ---------------------------------------------------------------------------
def test_gravity_is_pinocchios_with_the_payload_appended(robot):
    com = np.array([0.01, -0.02, 0.05])
    gravity = GravityModel(robot.model, robot.tool_frame_id, com)
    q = robot.sample_configurations(10, np.random.default_rng(0))
    for mass in (0.0, 2.5):
        model = gravity.with_payload(mass)
        data = model.createData()
        expected = np.array([pin.computeGeneralizedGravity(model, data, qi) for qi in q])
        assert np.allclose(gravity.torques(q, np.full(10, mass)), expected, rtol=0, atol=1e-10)
    # the derivatives are Pinocchio's too: against central differences of the torques
    mass = np.full(10, 3.0)
    h = 1e-6
    numeric = np.stack(
        [
            (gravity.torques(q + h * e, mass) - gravity.torques(q - h * e, mass)) / (2 * h)
            for e in np.eye(6)
        ],
        axis=2,
    )
    assert np.allclose(gravity.torque_derivatives(q, mass), numeric, atol=1e-6)


def test_link_angles_solve_the_deflection_equation(robot):
    gravity = GravityModel(robot.model, robot.tool_frame_id)
    q = robot.sample_configurations(20, np.random.default_rng(1))
    mass = np.linspace(0.0, 5.0, 20)
    q_link = gravity.link_angles(q, mass, COMPLIANCE)
    assert np.max(np.abs(q_link + COMPLIANCE * gravity.torques(q_link, mass) - q)) < 1e-14
    assert np.max(np.abs(q_link - q)) > 1e-4  # the wrists deflect by a tenth of a mrad or more


def test_an_arm_without_inertias_is_refused(robot):
    model = pin.Model(robot.model)
    for i in range(model.njoints):
        model.inertias[i] = pin.Inertia.Zero()
    with pytest.raises(ConfigError, match="carry no inertias"):
        GravityModel(model, robot.tool_frame_id, where="some.urdf")


# --- the model -------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["complete", "dh-frame-tool"])
def test_jacobian_against_finite_differences(robot, kind):
    if kind == "complete":
        base = Parameterization(robot, "complete")
    else:
        base = Parameterization(robot, "dh", None, "unknown", "unknown")
    model = CompliantModel(base, [0.01, 0.0, 0.05])
    rng = np.random.default_rng(2)
    q = with_payload(robot.sample_configurations(6, rng), rng.uniform(0, 5, 6))
    x = np.r_[rng.normal(0.0, 1e-4, base.n), COMPLIANCE]
    jacobian = model.jacobians(q, x)
    numeric = position_jacobian_fd(model, q, x)
    scale = np.max(np.abs(jacobian), axis=(0, 1))
    assert np.all(np.max(np.abs(jacobian - numeric), axis=(0, 1)) <= 1e-6 * np.maximum(scale, 1))
    # joints 2-5 are seen; joint 6 turns the measured point about itself (it is on axis 6)
    assert np.all(scale[-5:-1] > 0.1) and scale[-1] < 1e-3 * scale[-5]


def test_compliant_model_of_a_compliant_truth_is_exact(robot):
    truth = make_truth(robot, "offsets:length_mm=0,angle_deg=0", np.random.default_rng(0))
    truth = truth.with_compliance(COMPLIANCE)
    model = CompliantModel(Parameterization(robot, "complete"))
    q = robot.sample_configurations(15, np.random.default_rng(3))
    payload = np.linspace(0, 5, 15)
    x = np.r_[np.zeros(42), COMPLIANCE]
    predicted = model.positions(with_payload(q, payload), x)
    assert np.max(np.abs(predicted - truth.tool_position(q, payload))) < 1e-10
    # (N, 6) poses carry no payload
    assert np.allclose(model.positions(q, x), truth.tool_position(q, 0.0), atol=1e-10)
    angles, mass = split_payload(with_payload(q, payload))
    assert np.array_equal(angles, q) and np.array_equal(mass, payload)


def test_ga_batch_is_the_model_to_first_order(robot):
    model = CompliantModel(Parameterization(robot, "complete"))
    rng = np.random.default_rng(4)
    q = with_payload(robot.sample_configurations(10, rng), rng.uniform(0, 5, 10))
    xs = np.stack([np.r_[rng.normal(0, 1e-4, 42), COMPLIANCE * s] for s in (0.0, 0.5, 1.0)])
    batch = model.batch(q)(xs)
    for x, out in zip(xs, batch, strict=True):
        exact = model.positions(q, x)
        deflection = exact - model.positions(q, np.r_[x[:42], np.zeros(6)])
        # first order: the remainder is a few percent of the deflection
        assert np.max(np.abs(out - exact)) <= 0.05 * max(np.max(np.abs(deflection)), 1e-9)


def test_fixed_joints_have_no_column(robot):
    model = CompliantModel(Parameterization(robot, "complete"), fixed=[2, 5])
    q = with_payload(robot.sample_configurations(4, np.random.default_rng(5)), 2.0)
    jacobian = model.jacobians(q, np.zeros(model.n))
    assert np.all(jacobian[:, :, [43, 46]] == 0) and np.any(jacobian[:, :, 44] != 0)
    assert model.with_fixed([3]).fixed == (2, 3, 5)


# --- the fit ---------------------------------------------------------------------------
def held_out_rms_mm(model, x, truth, robot, seed=99, n=200):
    """RMS |predicted − true| on fresh poses and payloads (0-5 kg), noise free, mm."""
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(n, rng)
    payload = draw_payloads((0.0, 5.0), n, rng)
    poses = model_inputs(model, Measurements.from_arrays(q, np.zeros((n, 3)), payload_kg=payload))
    error = model.positions(poses, x) - truth.tool_position(q, payload)
    return float(np.sqrt(np.mean(np.sum(error**2, axis=1)))) * 1e3


def test_compliant_fit_of_a_compliant_arm(robot):
    measurements, truth = cell(robot, COMPLIANCE, 60, seed=10)
    settings = CalibrationSettings(method="lm", seed=0)
    rigid = calibrate(robot, measurements, settings, model=Parameterization(robot, "complete"))
    model = CompliantModel(Parameterization(robot, "complete"))
    result = calibrate_compliant(robot, measurements, settings, model, progress=False)
    p = int(result.identified.sum())
    floor_mm = np.sqrt(3) * NOISE_M * np.sqrt(p / (3 * len(measurements))) * 1e3
    compliant_mm = held_out_rms_mm(result.model, result.x, truth, robot)
    rigid_mm = held_out_rms_mm(rigid.model, rigid.x, truth, robot)
    assert compliant_mm < 2.0 * floor_mm  # about 0.017 mm; the issue asks for 0.03
    assert rigid_mm > 10.0 * floor_mm  # about 0.33 mm: the geometry cannot absorb it
    summary = compliance_summary(result)
    status = {j["joint"]: j["status"] for j in summary["joints"]}
    assert status[1] == "not loaded" and status[6] == "not loaded"
    for joint in summary["joints"][1:3]:  # shoulder and elbow: within 4 sigma of the truth
        c = joint["compliance_rad_per_nm"]
        assert abs(c - COMPLIANCE[joint["joint"] - 1]) < 4 * joint["std_rad_per_nm"]
    assert np.all(result.model.compliance(result.x) >= 0)


def test_compliant_fit_of_a_rigid_arm_overfits_nothing(robot):
    measurements, truth = cell(robot, None, 60, seed=11)
    settings = CalibrationSettings(method="lm", seed=0)
    rigid = calibrate(robot, measurements, settings, model=Parameterization(robot, "complete"))
    model = CompliantModel(Parameterization(robot, "complete"))
    result = calibrate_compliant(robot, measurements, settings, model, progress=False)
    compliance = result.model.compliance(result.x)
    assert np.all(compliance >= 0)
    for j in compliance_summary(result)["joints"]:
        if j["status"] == "fitted":  # near 0: within 4 sigma
            assert j["compliance_rad_per_nm"] < 4 * j["std_rad_per_nm"]
    rigid_mm = held_out_rms_mm(rigid.model, rigid.x, truth, robot)
    compliant_mm = held_out_rms_mm(result.model, result.x, truth, robot)
    p = int(rigid.identified.sum())
    floor_mm = np.sqrt(3) * NOISE_M * np.sqrt(p / (3 * len(measurements))) * 1e3
    # the compliant fit adds at most 4 parameters: within what they can cost at the floor
    assert compliant_mm <= rigid_mm * np.sqrt((p + 4) / p) + 0.5 * floor_mm


def test_compensation_with_a_payload_lands_the_compliant_arm(robot):
    truth = make_truth(robot, "offsets:length_mm=0,angle_deg=0", np.random.default_rng(0))
    truth = truth.with_compliance(COMPLIANCE)
    model = CompliantModel(Parameterization(robot, "complete"))
    x = np.r_[np.zeros(42), COMPLIANCE]
    target = tool_down_pose([0.45, 0.1, 0.25])
    for mass in (0.0, 4.0):
        q = compensate(robot, model, x, target, "ik", payload_kg=mass)
        assert np.linalg.norm(truth.tool_position(q, mass) - target[:3, 3]) < 1e-9
    rigid_q = compensate(robot, Parameterization(robot, "complete"), np.zeros(42), target)
    assert np.linalg.norm(truth.tool_position(rigid_q, 4.0) - target[:3, 3]) > 1e-4


# --- payloads in the data --------------------------------------------------------------
def test_payload_specs():
    assert payload_range("2") == (2.0, 2.0) and payload_range("0:5") == (0.0, 5.0)
    assert payload_range([1, 3]) == (1.0, 3.0)
    for bad in ("-1", "5:0", "a:b", "1:2:3", "nan"):
        with pytest.raises(ConfigError, match="--payload-kg"):
            payload_range(bad)
    same = draw_payloads((0.0, 5.0), 5, np.random.default_rng(3))
    assert np.array_equal(same, draw_payloads((0.0, 5.0), 5, np.random.default_rng(3)))


def test_measurements_carry_payloads():
    q, p = np.zeros((3, 6)), np.ones((3, 3))
    assert np.array_equal(Measurements.from_arrays(q, p).payload_kg, np.zeros(3))
    m = Measurements.from_arrays(q, p, payload_kg=[0.0, 1.5, 3.0])
    assert m.has_payload and m.subset([2, 0]).payload_kg.tolist() == [3.0, 0.0]
    with pytest.raises(MeasurementError, match="line 3, column 'payload_kg': found -1"):
        Measurements.from_arrays(q, p, payload_kg=[0.0, -1.0, 3.0])
    with pytest.raises(MeasurementError, match="payload_kg has 2 rows"):
        Measurements.from_arrays(q, p, payload_kg=[0.0, 1.0])
