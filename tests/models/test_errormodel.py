"""The CasADi model P(q, p), N = dP/dp, and the first-order error model, against Pinocchio."""

import numpy as np
from helpers import random_offsets

from study import DHOffsets
from study.models import SymbolicModel, first_order_check

POSITION_TOL_M = 1e-9
JACOBIAN_TOL = 1e-6  # central differences of step 1e-6 on a metre-scale arm
FD_STEP = 1e-6


def test_casadi_positions_match_pinocchio(robot, rng):
    model = SymbolicModel.for_robot(robot)
    for _ in range(5):
        offsets = random_offsets(rng)
        q = robot.sample_configurations(200, rng)
        gap = np.linalg.norm(
            model.positions(q, offsets.to_vector()) - robot.tool_position(q, offsets), axis=1
        )
        assert gap.max() < POSITION_TOL_M
        rotations = model.rotations(q, offsets.to_vector())
        np.testing.assert_allclose(rotations, robot.tool_pose(q, offsets)[:, :3, :3], atol=1e-9)


def test_jacobian_matches_central_differences_of_pinocchio(robot, rng):
    model = SymbolicModel.for_robot(robot)
    q = robot.sample_configurations(10, rng)
    x0 = random_offsets(rng).to_vector()
    jacobians = model.jacobians(q, x0)
    for k in range(24):
        step = np.zeros(24)
        step[k] = FD_STEP
        plus = robot.tool_position(q, DHOffsets.from_vector(x0 + step))
        minus = robot.tool_position(q, DHOffsets.from_vector(x0 - step))
        np.testing.assert_allclose(
            jacobians[:, :, k], (plus - minus) / (2 * FD_STEP), atol=JACOBIAN_TOL
        )


def test_first_order_remainder_shrinks_quadratically(robot, rng):
    q = robot.sample_configurations(100, rng)
    offsets = random_offsets(rng)
    check = first_order_check(robot, offsets, q)
    assert check["max_displacement_mm"] > 0.5
    assert check["max_remainder_mm"] < 0.05 * check["max_displacement_mm"]
    assert 3.5 < check["remainder_ratio"] < 4.5


def test_symbolic_model_equals_the_reference_column_chain(robot, rng):
    import reference_kinematics as reference

    model = SymbolicModel.for_robot(robot)
    function = reference.symbolic_tool_pose(robot.dh, robot.tool_in_flange)
    for qi in robot.sample_configurations(20, rng):
        p = random_offsets(rng).to_vector()
        position, rotation = (np.array(v) for v in function(qi, p))
        np.testing.assert_allclose(model.positions(qi, p)[0], position[:, 0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(model.rotations(qi, p)[0], rotation, rtol=0, atol=1e-15)
