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
    SerialParameterization,
    build_serial_model,
    compliant_serial_model,
    serial_candidates,
    serial_model,
    with_payload,
)
from study.simulation import TrueRobot, draw_placement_errors, make_truth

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


def _compliant_truth(robot, placement_errors):
    """The simulator's compliant TIAGo: these placement errors (the serial complete
    model's, known frame and tool), arm_2 and arm_3 twisting."""
    placed = SerialParameterization(robot, "known", "known")
    return TrueRobot(robot, placed.pinocchio_model(placement_errors), "test").with_compliance(
        COMPLIANCE
    )


def _fitted_model(robot, q):
    """The compliant model ``calibrate --model complete --compliance`` fits on poses q."""
    return compliant_serial_model(
        robot, Measurements.from_arrays(q, np.zeros((len(q), 3))), "known", "known"
    )


def _first_order_bias(truth, model, identified, q, placement_errors):
    """Shape (n,): what the fit makes of the nominal geometry's torques, to first order.

    The fit computes the gravity torques on the nominal geometry, the truth on its own
    (its placements off by millimetres: the masses sit elsewhere). Where the truth's
    links would sit under the nominal torques, its point moves by Δ (the truth's
    geometry, :class:`study.kinematics.GravityModel` of the nominal robot, no fitted
    model involved); least squares takes −J⁺·Δ of it into the parameters, J the
    model's Jacobian at the truth (its free placement components, its compliances).
    """
    nominal = GravityModel(truth.robot.model, truth.robot.tool_frame_id)
    q_link = nominal.link_angles(q, np.zeros(len(q)), COMPLIANCE)
    moved = truth.robot.tool_pose(q_link, model=truth.model)[:, :3, 3]
    miss = (moved - truth.tool_position(q)).ravel()
    full = model.base.base
    star = np.r_[placement_errors[[full.names.index(n) for n in model.base.names]], COMPLIANCE]
    free = np.flatnonzero(identified)
    inputs = model.inputs(q, np.zeros(len(q)))
    jacobian = model.jacobians(inputs, star)[:, :3, free].reshape(miss.size, -1)
    bias = np.zeros(model.n)
    bias[free] = -np.linalg.lstsq(jacobian, miss, rcond=None)[0]
    return bias


def _default_truth(tiago):
    """The default simulated TIAGo (placement errors, seed 1) twisting, and its errors."""
    truth = make_truth(tiago, "placement-errors:seed=1", np.random.default_rng(0))
    truth = truth.with_compliance(COMPLIANCE)
    full = SerialParameterization(tiago, "known", "known")
    errors = draw_placement_errors(full, np.random.default_rng(1), 1e-3, 1e-3)
    check = tiago.sample_configurations(5, np.random.default_rng(0))
    assert np.allclose(  # the draw of the truth's seed 1
        _compliant_truth(tiago, errors).tool_position(check), truth.tool_position(check), atol=1e-12
    )
    return truth, errors


def test_the_compliance_bias_of_a_misplaced_truth_is_its_first_order_mismatch(tiago):
    """Noise-free rows of the default TIAGo: the compliances come out off the truth by
    the first-order bias (0.46 % on arm_2, 0.77 % on arm_3 here), to within 2 % of it
    (0.1 % and 0.2 % here; the rest is second order): the bias the noisy test allows is
    the one the fit really has, and its reason the one given."""
    truth, errors = _default_truth(tiago)
    q = tiago.sample_configurations(60, np.random.default_rng(5))
    exact = truth.tool_position(q)
    measurements = Measurements.from_arrays(q, exact)
    result = calibrate_compliant(tiago, measurements, LM, _fitted_model(tiago, q), progress=False)
    model = result.model
    bias = _first_order_bias(truth, model, result.identified, q, errors)[model.n_base :]
    offset = model.compliance(result.x) - COMPLIANCE
    assert np.all(np.abs(offset[2:4] - bias[2:4]) < 0.02 * np.abs(bias[2:4])), (offset, bias)


def test_compliances_recovered_with_noise_within_four_sigma_of_the_truth_plus_its_bias(tiago):
    """Five noise draws (seeds fixed in advance) of the default simulated TIAGo (every
    placement off by 1 mm / 1 mrad per component), 60 poses at 0.1 mm: arm_2's and
    arm_3's compliances within 4 σ̂ of the truth shifted by its computed first-order bias
    (:func:`_first_order_bias`, about 0.5 σ on arm_2 and 0.85 σ on arm_3). σ̂ is a
    t-scaled σ with ~145 degrees of freedom, P(|t| > 4) ≈ 1e-4: 10 such z-scores exceed
    4 by chance with probability about 1e-3.
    """
    truth, errors = _default_truth(tiago)
    for seed in range(11, 16):
        rng = np.random.default_rng(seed)
        q = tiago.sample_configurations(60, rng)
        exact = truth.tool_position(q)
        noisy = Measurements.from_arrays(q, exact + rng.normal(0, NOISE_M, exact.shape))
        result = calibrate_compliant(tiago, noisy, LM, _fitted_model(tiago, q), progress=False)
        model = result.model
        bias = _first_order_bias(truth, model, result.identified, q, errors)
        fitted = model.compliance(result.x)
        for j in (2, 3):
            k = model.n_base + j
            z = (fitted[j] - COMPLIANCE[j] - bias[k]) / result.std[k]
            assert abs(z) < 4.0, (seed, j + 1, z, bias[k] / result.std[k])
