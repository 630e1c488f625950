"""The UR5 description, D-H offsets on the Pinocchio model, and the D-H chain."""

import numpy as np
import pinocchio as pin
import pytest
from helpers import random_offsets

from study import DHOffsets, RobotError, load_robot
from study.errors import ConfigError
from study.kinematics import batched_tool_positions, frame_poses

POSITION_TOL_M = 1e-9
ANGLE_TOL_RAD = 1e-9
SIGMA_LENGTH_M = 1e-3
SIGMA_ANGLE_RAD = np.deg2rad(0.1)


def rotation_angle(a, b):
    return np.linalg.norm(pin.log3(a.T @ b))


def test_zero_offsets_dh_chain_equals_urdf_tool0(robot, rng):
    q = robot.sample_configurations(1000, rng)
    from_urdf = robot.tool_pose(q)
    for qi, pose in zip(q, from_urdf, strict=True):
        chain = frame_poses(robot.dh, qi)[-1] @ robot.tool_in_flange
        assert np.linalg.norm(chain[:3, 3] - pose[:3, 3]) < POSITION_TOL_M
        assert rotation_angle(chain[:3, :3], pose[:3, :3]) < ANGLE_TOL_RAD


def test_base_frame_is_base_link_rotated_by_pi(robot):
    base_link = robot.model.frames[robot.model.getFrameId("base_link")].placement.homogeneous
    expected = base_link @ np.diag([-1.0, -1.0, 1.0, 1.0])
    np.testing.assert_allclose(robot.base_in_world, expected, atol=1e-12)


def test_offsets_model_equals_perturbed_dh_chain(robot, rng):
    for _ in range(5):
        offsets = random_offsets(rng)
        q = robot.sample_configurations(100, rng)
        poses = robot.tool_pose(q, offsets)
        table = robot.dh.perturbed(offsets)
        for qi, pose in zip(q, poses, strict=True):
            chain = frame_poses(table, qi)[-1] @ robot.tool_in_flange
            assert np.linalg.norm(chain[:3, 3] - pose[:3, 3]) < POSITION_TOL_M
            assert rotation_angle(chain[:3, :3], pose[:3, :3]) < ANGLE_TOL_RAD
        batched = batched_tool_positions(robot.dh, q, offsets.to_vector()[None])[0]
        assert np.max(np.linalg.norm(batched - poses[:, :3, 3], axis=1)) < POSITION_TOL_M


def test_offsets_round_trip_and_names():
    x = np.arange(24.0)
    offsets = DHOffsets.from_vector(x)
    np.testing.assert_array_equal(offsets.to_vector(), x)
    assert offsets.names[5] == "d_alpha_rad[5]" and offsets.names[23] == "d_d_m[5]"
    assert offsets.as_dict()["d_theta_rad[5]"] == 17.0
    with pytest.raises(ConfigError):
        DHOffsets.from_vector(np.zeros(23))


def test_tool_position_shapes_and_units(robot):
    single = robot.tool_position(np.zeros(6))
    assert single.shape == (3,)
    # the stretched UR5 reaches a2 + a3 = 0.81725 m along -x of its base frame
    assert single[0] == pytest.approx(-0.81725, abs=1e-12)
    assert robot.tool_position(np.zeros((4, 6))).shape == (4, 3)


def test_unknown_robot_lists_available():
    with pytest.raises(ConfigError, match="available robots are .*ur5"):
        load_robot("ur55")


def test_wrong_dh_table_is_refused(tmp_path, robot):
    text = robot.spec.source.read_text().replace("0.10915", "0.2")
    text = text.replace('urdf = "example-robot-data:ur5"', f'urdf = "{robot.spec.urdf_path}"')
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(RobotError, match="does not reproduce"):
        load_robot(path)


def test_chain_equals_the_reference_chains_and_pinocchio(robot, rng):
    """The package's chain against the former closed-form and column chains (tests/reference_kinematics)."""
    import reference_kinematics as reference

    from study.kinematics import link_transform

    for _ in range(5):
        table = robot.dh.perturbed(random_offsets(rng))
        for qi in robot.sample_configurations(20, rng):
            for i in range(6):
                args = (table.alpha_rad[i], table.a_m[i], table.theta_rad[i] + qi[i], table.d_m[i])
                np.testing.assert_array_equal(
                    link_transform(*args), reference.link_transform(*args)
                )
            for mine, theirs in zip(
                frame_poses(table, qi), reference.frame_poses(table, qi), strict=True
            ):
                np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-15)
    offsets = np.stack([random_offsets(rng).to_vector() for _ in range(4)])
    q = robot.sample_configurations(30, rng)
    tool = robot.tool_in_flange[:3, 3]
    mine = batched_tool_positions(robot.dh, q, offsets, tool)
    np.testing.assert_allclose(
        mine, reference.batched_tool_positions(robot.dh, q, offsets, tool), rtol=0, atol=1e-15
    )
    for p, x in enumerate(offsets):
        expected = robot.tool_position(q, DHOffsets.from_vector(x))
        assert np.max(np.abs(mine[p] - expected)) < POSITION_TOL_M
