"""The dh and complete parameterizations: CasADi, NumPy batch and Pinocchio agree."""

import numpy as np
import pytest

from study.errors import ConfigError
from study.models import (
    Parameterization,
    SymbolicModel,
    kabsch,
    linearisation_check,
    measured_points_by_pinocchio,
)

POSITION_TOL_M = 1e-9
JACOBIAN_TOL = 1e-6
FD_STEP = 1e-6
SIGMA = 1e-3

CASES = [
    ("dh", "known", "known"),
    ("dh", "unknown", "unknown"),
    ("complete", "known", "known"),
    ("complete", "unknown", "unknown"),
]


def make(robot, rng, kind, frame, tool):
    base_in_measurement = None
    if frame == "unknown":
        base_in_measurement = np.eye(4)
        base_in_measurement[:3, 3] = [1.5, -0.4, 0.3]
        base_in_measurement[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0] * np.array([1, 1, 1])
        if np.linalg.det(base_in_measurement[:3, :3]) < 0:
            base_in_measurement[:3, 0] *= -1
    return Parameterization(
        robot,
        kind,
        base_in_measurement,
        frame,
        tool,
        tool_point_m=[0.01, 0.02, 0.05] if tool == "unknown" else None,
    )


@pytest.mark.parametrize(("kind", "frame", "tool"), CASES)
def test_casadi_batch_and_pinocchio_agree(robot, rng, kind, frame, tool):
    model = make(robot, rng, kind, frame, tool)
    q = robot.sample_configurations(50, rng)
    x = rng.normal(0, SIGMA, model.n)
    casadi = model.positions(q, x)
    batch = model.batch(q)(np.stack([x, 0 * x]))
    pinocchio = measured_points_by_pinocchio(model, x, q)
    assert np.max(np.abs(casadi - pinocchio)) < POSITION_TOL_M
    assert np.max(np.abs(batch[0] - pinocchio)) < POSITION_TOL_M
    assert np.max(np.abs(batch[1] - measured_points_by_pinocchio(model, 0 * x, q))) < POSITION_TOL_M


@pytest.mark.parametrize(("kind", "frame", "tool"), CASES)
def test_jacobian_matches_central_differences(robot, rng, kind, frame, tool):
    model = make(robot, rng, kind, frame, tool)
    q = robot.sample_configurations(5, rng)
    x = rng.normal(0, SIGMA, model.n)
    jacobians = model.jacobians(q, x)
    for k in range(model.n):
        step = np.zeros(model.n)
        step[k] = FD_STEP
        fd = (
            measured_points_by_pinocchio(model, x + step, q)
            - measured_points_by_pinocchio(model, x - step, q)
        ) / (2 * FD_STEP)
        np.testing.assert_allclose(
            jacobians[:, :, k], fd, atol=JACOBIAN_TOL, err_msg=model.names[k]
        )


def test_dh_parameterization_equals_symbolic_model(robot, rng):
    q = robot.sample_configurations(20, rng)
    x = rng.normal(0, SIGMA, 24)
    model = Parameterization(robot, "dh")
    np.testing.assert_allclose(
        model.positions(q, x), SymbolicModel.for_robot(robot).positions(q, x), atol=1e-12
    )
    np.testing.assert_allclose(
        model.jacobians(q, x), SymbolicModel.for_robot(robot).jacobians(q, x), atol=1e-12
    )


def test_complete_model_linearisation_is_quadratic(robot, rng):
    model = Parameterization(robot, "complete")
    check = linearisation_check(
        model, rng.normal(0, SIGMA, model.n), robot.sample_configurations(50, rng)
    )
    assert 3.5 < check["remainder_ratio"] < 4.5


def test_kabsch_recovers_a_rigid_transform(rng):
    points = rng.normal(size=(20, 3))
    truth = np.eye(4)
    truth[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    if np.linalg.det(truth[:3, :3]) < 0:
        truth[:3, 0] *= -1
    truth[:3, 3] = [1.0, 2.0, 3.0]
    moved = points @ truth[:3, :3].T + truth[:3, 3]
    np.testing.assert_allclose(kabsch(points, moved), truth, atol=1e-12)


def test_bad_choices_are_refused(robot):
    with pytest.raises(ConfigError, match="model 'hayati'"):
        Parameterization(robot, "hayati")
    with pytest.raises(ConfigError, match="tool_point"):
        Parameterization(robot, "dh", tool_point="maybe")


def test_plain_dh_jacobian_and_positions_equal_casadi(robot, rng):
    model = Parameterization(robot, "dh")
    q = robot.sample_configurations(40, rng)
    x = rng.normal(size=model.n) * SIGMA
    position, jacobian = model.symbolic()
    symbolic = np.array(jacobian.map(len(q))(q.T, x)).reshape(3, len(q), model.n)
    np.testing.assert_allclose(
        model.jacobians(q, x), symbolic.transpose(1, 0, 2), rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(
        model.positions(q, x), np.array(position.map(len(q))(q.T, x)).T, rtol=0, atol=1e-12
    )


def test_geometric_jacobian_is_the_former_code_to_the_bit(robot, rng):
    """Same operations in the same order as tests/reference_kinematics.tool_point_jacobians."""
    import reference_kinematics as reference

    model = Parameterization(robot, "dh")
    q = robot.sample_configurations(60, rng)
    x = rng.normal(size=model.n) * SIGMA
    tool = model.tool_in_flange[:3, 3]
    np.testing.assert_array_equal(
        model.jacobians(q, x), reference.tool_point_jacobians(robot.dh, q, x, tool)
    )


def test_every_model_is_a_kinematic_model(robot, rng):
    from study.models import (
        MEMBERS,
        KinematicModel,
        SubsetParameterization,
        WithOrientation,
        frame_and_tool_only,
    )

    full = make(robot, rng, "dh", "unknown", "unknown")
    models = [
        full,
        make(robot, rng, "complete", "known", "known"),
        SubsetParameterization(full, ["d_theta_rad[1]", "tool_x_m"], "two"),
        frame_and_tool_only(full),
        WithOrientation(full, 0.05),
    ]
    q = robot.sample_configurations(4, rng)
    for model in models:
        assert isinstance(model, KinematicModel), type(model).__name__
        for name in MEMBERS:
            assert hasattr(type(model), name) or name in vars(model), (type(model).__name__, name)
        assert "__getattr__" not in vars(type(model))
        x = rng.normal(0, SIGMA, model.n)
        k = model.positions(q, x).shape[1]
        assert model.jacobians(q, x).shape == (4, k, model.n)
        np.testing.assert_allclose(model.at(q).positions(x), model.positions(q, x), atol=1e-12)
        assert model.batch(q)(x[None]).shape == (1, 4, k)
        assert len(model.names) == len(model.units) == model.is_angle.size == model.n
        assert model.prior_sigma(1e-3, 1e-3).shape == (model.n,)
    assert not isinstance(object(), KinematicModel)


def test_the_unknown_frame_note_names_what_the_model_cannot_tell(robot):
    """With the complete model joint 1's whole placement is confounded with the frame, not its zero alone."""
    from study.models import Parameterization, frame_notes

    complete = frame_notes(Parameterization(robot, "complete", measurement_frame="unknown"))
    dh = frame_notes(Parameterization(robot, "dh", measurement_frame="unknown"))
    assert "joint 1's whole placement error" in complete[0]
    assert "joint 1's own zero" in dh[0] and "whole placement" not in dh[0]
