"""The modified D-H table derived from a serial arm's joint axes, against Pinocchio.

Robots: the Z1 (6R), the TIAGo (a prismatic torso and 7 revolute joints) and the UR5
loaded from its URDF as a ``[chain]``, whose derived table is compared with the one typed
in robots/ur5.toml.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import chain_description, tilted_z1

from study import load_robot
from study.errors import RobotError
from study.kinematics import (
    MATRIX,
    aligned_links_from_dh,
    chain,
    dh_from_chain,
    dh_links,
    tool_in_base_from_dh,
)

#: The D-H chain reproduces Pinocchio's poses to this (m, and rad for the rotations).
FK_TOL = 1e-10
UR5_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)


@pytest.fixture(scope="module")
def ur5_chain(tmp_path_factory):
    """The UR5 from its URDF as a [chain] (no D-H table typed): base ``base``, tool ``tool0``."""
    folder = tmp_path_factory.mktemp("ur5chain")
    path = chain_description(
        folder / "ur5chain.toml", "ur5chain", "example-robot-data:ur5", "base", "tool0", UR5_JOINTS
    )
    return load_robot(path)


@pytest.fixture
def arm(request, ur5_chain, odd_arm):
    """The robot named by the test's ``name`` parameter."""
    name = request.node.callspec.params["name"]
    return {"ur5chain": ur5_chain, "odd": odd_arm}.get(name) or load_robot(name)


@pytest.mark.parametrize("name", ["z1", "tiago", "ur5chain", "odd"])
def test_derived_table_is_pinocchio_at_random_configurations(name, arm):
    robot = arm
    table = dh_from_chain(robot)
    q = robot.sample_configurations(50, np.random.default_rng(0))
    q = np.vstack([np.zeros(robot.n_joints), q])
    for qi, expected in zip(q, robot.tool_pose(q), strict=True):
        assert np.allclose(tool_in_base_from_dh(table, qi), expected, rtol=0, atol=FK_TOL)


@pytest.mark.parametrize("name", ["z1", "tiago", "ur5chain", "odd"])
def test_every_dh_frame_sits_on_its_joint_axis_as_pinocchio_moves_it(name, arm):
    """z_i is joint i's axis (direction and line) by Pinocchio's joint Jacobian at q = 0."""
    robot = arm
    table = dh_from_chain(robot)
    model, data = robot.model, robot.model.createData()
    jacobian = pin.computeJointJacobians(model, data, pin.neutral(model))  # world, at its origin
    links = dh_links(table, np.zeros(4 * robot.n_joints), np.zeros(robot.n_joints), MATRIX)
    frame = robot.base_in_world @ table.dh0_in_base
    for j, (link, kind) in enumerate(zip(links, table.kinds, strict=True)):
        frame = chain([link], MATRIX, frame)
        linear, angular = jacobian[:3, j], jacobian[3:, j]
        if kind == "revolute":  # a rotation about z_i through o_i: v = o_i × ω
            assert np.allclose(frame[:3, 2], angular, atol=1e-12)
            assert np.allclose(np.cross(frame[:3, 3], angular), linear, atol=1e-12)
        else:
            assert np.allclose(frame[:3, 2], linear, atol=1e-12) and np.allclose(angular, 0)


def test_ur5_derived_from_its_urdf_is_the_typed_table(ur5_chain):
    """Like for like: robots/ur5.toml's table follows the conventions the derivation chooses.

    Frame 0 on the base frame (axis 1 through its origin: d_1 is the shoulder height),
    x_i the sign nearer x_{i-1} (so every theta_i is 0 and a_2, a_3 are negative, as UR
    writes them), parallel axes 2-4 by the normal through the previous origin (the
    shoulder and elbow offsets collapse into d_4), frame 6 at the foot of tool0 on axis 6
    (d_6 = 0.0823). No convention differs: the base and tool transforms are the identity.
    The URDF types pi/2 as 1.57079632679, 4.9e-12 rad short: the tolerance is 1e-11.
    """
    table, typed = dh_from_chain(ur5_chain), load_robot("ur5").dh
    for derived, expected in (
        (table.alpha_rad, typed.alpha_rad),
        (table.a_m, typed.a_m),
        (table.theta_rad, typed.theta_rad),
        (table.d_m, typed.d_m),
    ):
        assert np.allclose(derived, expected, rtol=0, atol=1e-11)
    assert np.allclose(table.dh0_in_base, np.eye(4), atol=1e-11)
    assert np.allclose(table.tool_in_last, load_robot("ur5").tool_in_flange, atol=1e-11)


@pytest.mark.parametrize("name", ["z1", "tiago", "odd"])
def test_aligned_links_of_the_nominal_table_are_the_robots(name, arm):
    robot = arm
    table = dh_from_chain(robot)
    links, tool = aligned_links_from_dh(table, np.zeros(4 * robot.n_joints), table.tool_in_last)
    for link, expected in zip(links, robot.nominal_links, strict=True):
        assert np.allclose(link, expected, atol=1e-12)
    assert np.allclose(tool, robot.tool_in_flange, atol=1e-12)


def test_nearly_parallel_axes_have_no_dh_form(tmp_path):
    """Joint 3 a micro-radian off parallel to joint 2: their common normal is ~350 km away."""
    robot = load_robot(tilted_z1(tmp_path, 1e-6))
    with pytest.raises(RobotError) as raised:
        dh_from_chain(robot)
    message = str(raised.value)
    assert "\n" not in message and str(tmp_path / "z1_tilted.toml") in message
    assert "'joint2' and 'joint3'" in message and "no D-H form" in message


def test_a_clearly_skew_pair_has_a_dh_form(tmp_path):
    """The same file with joint 3 turned by 0.1 rad: a common normal near the arm, exact FK."""
    robot = load_robot(tilted_z1(tmp_path, 0.1))
    table = dh_from_chain(robot)
    q = robot.sample_configurations(20, np.random.default_rng(1))
    for qi, expected in zip(q, robot.tool_pose(q), strict=True):
        assert np.allclose(tool_in_base_from_dh(table, qi), expected, rtol=0, atol=FK_TOL)
    assert abs(table.alpha_rad[2]) > 0.09  # the twist is the tilt the D-H table carries


def _joint(name: str, kind: str, parent: str, child: str, xyz: str, axis: str, rpy: str) -> str:
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
    )


@pytest.fixture(scope="module")
def odd_arm(tmp_path_factory):
    """A made-up arm with every case: collinear axes 1-2 (a lift along the turntable's axis),
    a skew pair 2-3, a parallel pair 3-4, a tilted last axis, and a tool off it."""
    folder = tmp_path_factory.mktemp("odd")
    links = "".join(f'<link name="l{i}"/>' for i in range(6))
    joints = [
        _joint("j1", "revolute", "l0", "l1", "0.05 -0.02 0.1", "0 0 1", "0 0 0.3"),
        _joint("j2", "prismatic", "l1", "l2", "0 0 0.2", "0 0 1", "0 0 0"),
        _joint("j3", "revolute", "l2", "l3", "0.3 0 0", "0 1 0", "0 0 0"),
        _joint("j4", "revolute", "l3", "l4", "0.4 0.1 0.05", "0 1 0", "0 0 0"),
        _joint("j5", "revolute", "l4", "l5", "0.1 0 0", "1 0 0", "0.2 0.4 0"),
    ]
    tool = (
        '<link name="tool"/><joint name="tool_joint" type="fixed"><parent link="l5"/>'
        '<child link="tool"/><origin xyz="0.05 0.03 0.02" rpy="0.1 0.2 0.3"/></joint>'
    )
    (folder / "odd.urdf").write_text(
        f'<robot name="odd">{links}{"".join(joints)}{tool}</robot>', encoding="utf-8"
    )
    names = ["j1", "j2", "j3", "j4", "j5"]
    return load_robot(
        chain_description(folder / "odd.toml", "odd", "odd.urdf", "l0", "tool", names)
    )


def test_collinear_skew_parallel_and_prismatic_axes_have_their_dh_form(odd_arm):
    table = dh_from_chain(odd_arm)
    assert table.kinds[1] == "prismatic"
    assert np.isclose(table.a_m[1], 0) and np.isclose(table.alpha_rad[1], 0)  # collinear 1-2
    assert np.isclose(abs(table.a_m[2]), 0.3) and np.isclose(abs(table.alpha_rad[2]), np.pi / 2)
    assert np.isclose(table.alpha_rad[3], 0) and np.isclose(table.d_m[2], 0)  # parallel 3-4
    assert not np.allclose(table.dh0_in_base, np.eye(4))  # the base transform carries j1's place
