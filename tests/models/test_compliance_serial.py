"""Joint compliance on a serial arm of any length: the TIAGo's torso and seven arm joints.

Gravity is Pinocchio's on the reduced model (the head locked); the compliant model wraps
the serial complete model; a joint the poses do not load is held at zero. Bounds are
multiples of the floor σ·√(p/(3n)) per axis of p fitted parameters on n poses.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import position_jacobian_fd

from study import load_robot
from study.calibration import CalibrationSettings, calibrate_compliant, calibrate_model
from study.kinematics import GravityModel, has_inertias
from study.measurements import Measurements
from study.models import (
    MIN_TORQUE_SPAN_NM,
    CompliantModel,
    build_serial_model,
    compliant_serial_model,
    serial_candidates,
    serial_model,
    with_payload,
)

NOISE_M = 1e-4
#: A compliant TIAGo: the shoulder (arm_2, joint 3) and arm_3 (joint 4) twist, as the real
#: one's fit says (about 5e-4 and 2e-3 rad/Nm); every other joint rigid.
COMPLIANCE = np.array([0.0, 0.0, 5e-4, 2e-3, 0.0, 0.0, 0.0, 0.0])
LM = CalibrationSettings(method="lm", loss="linear")


@pytest.fixture(scope="module")
def tiago():
    return load_robot("tiago")


def test_gravity_has_one_torque_per_joint_and_is_pinocchios(tiago):
    gravity = GravityModel(tiago.model, tiago.tool_frame_id)
    q = tiago.sample_configurations(8, np.random.default_rng(0))
    for mass in (0.0, 1.5):
        model = gravity.with_payload(mass)
        data = model.createData()
        expected = np.array([pin.computeGeneralizedGravity(model, data, qi) for qi in q])
        torques = gravity.torques(q, np.full(8, mass))
        assert torques.shape == (8, tiago.n_joints) == (8, 8)
        assert np.allclose(torques, expected, rtol=0, atol=1e-10)
    q_link = gravity.link_angles(q, np.zeros(8), COMPLIANCE)
    residual = q_link + COMPLIANCE * gravity.torques(q_link, np.zeros(8)) - q
    assert np.max(np.abs(residual)) < 1e-12


def test_the_joints_the_poses_do_not_load_are_held_at_zero(tiago):
    model = CompliantModel(build_serial_model(tiago, None, "known", "known"))
    assert model.n_joints == 8 and model.names[-8] == "compliance_j1_m_per_n"
    assert model.units[-8:] == ("m/N",) + ("rad/Nm",) * 7  # the torso lift is prismatic
    q = tiago.sample_configurations(40, np.random.default_rng(1))
    loaded = model.loaded_on(q)
    span = np.ptp(GravityModel(tiago.model, tiago.tool_frame_id).torques(q, np.zeros(40)), axis=0)
    assert list(loaded.unloaded) == [j + 1 for j in range(8) if span[j] < MIN_TORQUE_SPAN_NM]
    # the torso carries the same weight in every pose, arm_1 turns about the vertical
    assert {1, 2} <= set(loaded.unloaded) and 3 not in loaded.unloaded
    assert span[0] < 1e-6 and span[1] < 1e-6 and span[2] > 10 * MIN_TORQUE_SPAN_NM
    x = np.r_[np.zeros(model.n_base), np.ones(8)]
    assert np.all(loaded.compliance(x)[np.array(loaded.unloaded) - 1] == 0.0)
    # the record says why, and a calibration folder's description rebuilds it
    assert loaded.describe()["compliance"]["unloaded_joints"] == list(loaded.unloaded)


def test_jacobian_against_finite_differences(tiago):
    rng = np.random.default_rng(2)
    q = with_payload(tiago.sample_configurations(5, rng), rng.uniform(0, 2, 5))
    model = CompliantModel(build_serial_model(tiago, None, "known", "known"), [0, 0, 0.05])
    x = np.r_[rng.normal(0.0, 1e-4, model.n_base), COMPLIANCE + 1e-4]
    jacobian = model.jacobians(q, x)
    numeric = position_jacobian_fd(model, q, x)
    scale = np.maximum(np.max(np.abs(jacobian), axis=(0, 1)), 1.0)
    assert np.all(np.max(np.abs(jacobian - numeric), axis=(0, 1)) <= 1e-6 * scale)


def _cell(robot, poses, seed):
    """Noisy measurements of a TIAGo whose joints 3 and 4 twist, its geometry nominal."""
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(poses, rng)
    truth = CompliantModel(build_serial_model(robot, None, "known", "known"))
    x = np.r_[np.zeros(truth.n_base), COMPLIANCE]
    exact = truth.positions(q, x)
    return Measurements.from_arrays(q, exact + rng.normal(0, NOISE_M, exact.shape)), exact


def test_a_compliant_tiago_is_fitted_to_the_noise_floor(tiago):
    measurements, _ = _cell(tiago, 80, seed=3)
    check, exact = _cell(tiago, 40, seed=4)
    model = compliant_serial_model(tiago, measurements, "known", "known")
    result = calibrate_compliant(tiago, measurements, LM, model, progress=False)
    rigid = calibrate_model(
        tiago, measurements, LM, serial_model(tiago, measurements, "complete", "known", "known")
    )
    p = int(result.identified.sum())
    floor_m = np.sqrt(3) * NOISE_M * np.sqrt(p / (3 * len(measurements)))

    def rms(fit):
        error = fit.model.positions(check.q, fit.x) - exact
        return float(np.sqrt(np.mean(np.sum(error**2, axis=1))))

    assert rms(result) < 2.0 * floor_m
    assert rms(rigid) > 5.0 * floor_m  # the geometry cannot absorb the twist
    fitted = result.model.compliance(result.x)
    sigma = result.std[result.model.n_base :]
    for j in (2, 3):  # joints 3 and 4, within 4 sigma of the truth
        assert abs(fitted[j] - COMPLIANCE[j]) < 4 * sigma[j]
    assert np.all(fitted >= 0)


def test_the_compliant_candidates_need_inertias(tiago):
    names = serial_candidates(tiago)
    assert has_inertias(tiago.model) and "complete+compliance" in names
    assert "complete+map1+compliance" in names
    massless = pin.Model(tiago.model)
    for i in range(massless.njoints):
        massless.inertias[i] = pin.Inertia.Zero()
    assert not has_inertias(massless)
