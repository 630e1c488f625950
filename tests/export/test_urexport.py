"""UR calibration.yaml export: the inverse of study.cell's reader, exact to rounding."""

from __future__ import annotations

import re

import numpy as np
import pytest
from helpers import SHARED_DATA, needs_data

from study import load_robot
from study.export import (
    AXES,
    UR10_DEFAULT_KINEMATICS,
    UR10E_DEFAULT_KINEMATICS,
    calibration_hash,
    calibration_yaml_text,
    default_kinematics,
    kinematics_from_links,
    read_ur_calibration,
    read_ur_calibration_yaml,
    rpy_near,
    ur_calibration_yaml,
)
from study.kinematics import UR5_DEFAULT_KINEMATICS, UR_JOINTS
from study.models import Parameterization, frame_and_tool_only
from study.simulation import FACTORY_FILES, factory_truth

POSITION_TOL_M = 1e-9
DEFAULT_VALUE_TOL = 1e-12  # m or rad: the nominal export against ur_description's numbers
ROTATION_TOL = 1e-12
#: The UR5's D-H table is derived from its URDF, which types pi/2 as 1.570796325: its
#: theta_2 and theta_4 are 4.9e-12 rad from the published defaults' zeros.
URDF_ROUNDING_RAD = 1e-11
# example-robot-data's UR5 URDF writes pi/2 as 1.57079632679: its tool0 is 1e-11 off ur_description's.
URDF_PI_TOL = 1e-10
SIGMA_LENGTH_M = 1e-3
SIGMA_ANGLE_RAD = 1e-3
CONFIGURATIONS = 300
SEED = 4242
ROBOTS = ("ur5", "ur10e")
FLOAT_LINE = re.compile(r"^\s+[a-z_0-9]+: -?[0-9]+\.[0-9]+(e[-+][0-9]+)?$")
needs_factory = needs_data(*FACTORY_FILES.values())


def assert_same_positions(robot, model_a, model_b, rng):
    q = robot.sample_configurations(CONFIGURATIONS, rng)
    gap = np.linalg.norm(
        robot.tool_position(q, model=model_a) - robot.tool_position(q, model=model_b), axis=1
    )
    assert gap.max() < POSITION_TOL_M


@pytest.mark.parametrize(
    "name, defaults",
    [
        ("ur5", UR5_DEFAULT_KINEMATICS),
        ("ur10", UR10_DEFAULT_KINEMATICS),
        ("ur10e", UR10E_DEFAULT_KINEMATICS),
    ],
)
def test_nominal_model_gives_ur_description_defaults(name, defaults):
    robot = load_robot(name)
    model = Parameterization(robot, "dh")
    calibration = read_ur_calibration(robot, ur_calibration_yaml(robot, model, np.zeros(model.n)))
    for joint in UR_JOINTS:
        written = [calibration.kinematics[joint][axis] for axis in AXES]
        np.testing.assert_allclose(written, defaults[joint], atol=DEFAULT_VALUE_TOL, err_msg=joint)
    np.testing.assert_allclose(calibration.tcp_in_tool0, np.eye(4), atol=URDF_PI_TOL)
    assert calibration.base_in_measurement is None


def test_ur10e_defaults_are_its_dh_links():
    robot = load_robot("ur10e")
    for joint, link in zip(UR_JOINTS, robot.link_transforms(), strict=True):
        values = UR10E_DEFAULT_KINEMATICS[joint]
        np.testing.assert_allclose(link[:3, 3], values[:3], atol=DEFAULT_VALUE_TOL)
        from pinocchio import rpy

        np.testing.assert_allclose(
            link[:3, :3], rpy.rpyToMatrix(*map(float, values[3:])), atol=ROTATION_TOL
        )


def test_defaults_of_another_robot_come_from_its_dh():
    ur5 = load_robot("ur5")

    class Renamed:
        name = "not-a-ur"
        link_transforms = ur5.link_transforms

    derived = default_kinematics(Renamed())
    for joint in UR_JOINTS:
        a, b = np.array(derived[joint]), np.array(UR5_DEFAULT_KINEMATICS[joint], float)
        np.testing.assert_allclose(a[:3], b[:3], atol=DEFAULT_VALUE_TOL)
        from pinocchio import rpy

        np.testing.assert_allclose(
            rpy.rpyToMatrix(*a[3:]), rpy.rpyToMatrix(*b[3:]), atol=URDF_ROUNDING_RAD
        )


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("kind", ["complete", "dh"])
def test_round_trip_reproduces_the_calibrated_model(name, kind):
    robot = load_robot(name)
    rng = np.random.default_rng(SEED)
    model = Parameterization(robot, kind, None, "unknown", "unknown")
    x = rng.normal(0.0, 1.0, model.n) * np.where(model.is_angle, SIGMA_ANGLE_RAD, SIGMA_LENGTH_M)
    text = ur_calibration_yaml(robot, model, x)
    assert_same_positions(
        robot, read_ur_calibration_yaml(robot, text), model.pinocchio_model(x), rng
    )
    calibration = read_ur_calibration(robot, text)
    np.testing.assert_allclose(
        calibration.base_in_measurement, model.measurement_frame_pose(x), atol=POSITION_TOL_M
    )


def test_round_trip_of_a_subset_model():
    robot = load_robot("ur10e")
    rng = np.random.default_rng(SEED + 1)
    model = frame_and_tool_only(Parameterization(robot, "dh", None, "unknown", "unknown"))
    x = rng.normal(0.0, 0.05, model.n)
    text = ur_calibration_yaml(robot, model, x)
    calibration = read_ur_calibration(robot, text)
    # the arm stays nominal: the marker goes to the TCP
    for joint in UR_JOINTS:
        np.testing.assert_allclose(
            [calibration.kinematics[joint][a] for a in AXES],
            UR10E_DEFAULT_KINEMATICS[joint],
            atol=DEFAULT_VALUE_TOL,
        )
    np.testing.assert_allclose(calibration.tcp_in_tool0[:3, 3], x[:3], atol=POSITION_TOL_M)
    assert_same_positions(robot, calibration.model, model.pinocchio_model(x), rng)


def test_format_hash_and_determinism():
    robot = load_robot("ur5")
    rng = np.random.default_rng(SEED + 2)
    model = Parameterization(robot, "complete")
    x = rng.normal(0.0, 1e-3, model.n)
    text = ur_calibration_yaml(robot, model, x)
    assert text == ur_calibration_yaml(robot, model, x.copy())
    lines = text.splitlines()
    assert lines[3] == "kinematics:"
    hash_lines = [line for line in lines if line.strip().startswith("hash:")]
    assert len(hash_lines) == 1 and re.fullmatch(r"  hash: calib_[0-9]+", hash_lines[0])
    values = [
        line
        for line in lines
        if not line.startswith("#") and line.strip().endswith(":") is False and "hash" not in line
    ]
    assert values and all(FLOAT_LINE.match(line) for line in values), [
        v for v in values if not FLOAT_LINE.match(v)
    ]
    kinematics = read_ur_calibration(robot, text).kinematics
    assert kinematics["hash"] == calibration_hash(kinematics)
    other = x.copy()
    other[0] += 1e-6
    assert ur_calibration_yaml(robot, model, other) != text
    assert not any(line.endswith(": -0.0") for line in lines)


def test_rpy_branch_nearest_the_reference():
    from pinocchio import rpy

    rotation = rpy.rpyToMatrix(np.pi / 2, np.pi, np.pi)
    np.testing.assert_allclose(
        rpy_near(rotation, (np.pi / 2, np.pi, np.pi)), (np.pi / 2, np.pi, np.pi), atol=ROTATION_TOL
    )
    roll, pitch, yaw = rpy_near(rotation)
    np.testing.assert_allclose(rpy.rpyToMatrix(roll, pitch, yaw), rotation, atol=ROTATION_TOL)
    assert (
        abs(roll + np.pi / 2) < ROTATION_TOL
        and abs(pitch) < ROTATION_TOL
        and abs(yaw) < ROTATION_TOL
    )


@needs_factory
@pytest.mark.parametrize("name", ["tungkw", "foodbanana"])
def test_reads_real_factory_files_as_study_cell_does(name):
    robot = load_robot("ur5")
    text = (SHARED_DATA / FACTORY_FILES[name]).read_text(encoding="utf-8")
    truth = factory_truth(robot, name)
    rng = np.random.default_rng(SEED + 3)
    assert_same_positions(robot, read_ur_calibration_yaml(robot, text), truth.model, rng)
    # and written again, from the chain in D-H frames
    from study.kinematics import chain_in_dh_frames, ur_yaml_chain
    from study.kinematics._ur import _read_yaml

    kinematics = _read_yaml(SHARED_DATA / FACTORY_FILES[name])["kinematics"]
    links, tool = chain_in_dh_frames(
        robot, ur_yaml_chain(kinematics), ur_yaml_chain(UR5_DEFAULT_KINEMATICS)
    )
    written, tcp = kinematics_from_links(robot, links, tool)
    again = read_ur_calibration_yaml(robot, calibration_yaml_text(robot, written, tcp))
    assert_same_positions(robot, again, truth.model, rng)
    for joint in UR_JOINTS:  # the real files' xyz survive exactly
        np.testing.assert_allclose(
            [written[joint][a] for a in AXES[:3]],
            [kinematics[joint][a] for a in AXES[:3]],
            atol=POSITION_TOL_M,
        )


def test_measurements_of_an_eight_joint_arm_are_written_and_read_back(tmp_path):
    """A serial arm of any length: the writer's header is q1..qn, the reader takes it back."""
    from study import load_robot
    from study.export import write_measurements
    from study.measurements import Measurements, read_measurements

    tiago = load_robot("tiago")  # the prismatic torso and seven revolute joints
    q = tiago.sample_configurations(5, np.random.default_rng(3))
    points = tiago.tool_position(q)
    path = tmp_path / "eight.csv"
    write_measurements(path, Measurements.from_arrays(q, points))
    assert path.read_text(encoding="utf-8").splitlines()[0] == "q1,q2,q3,q4,q5,q6,q7,q8,x,y,z"
    back = read_measurements(path, robot=tiago)
    np.testing.assert_array_equal(back.q, q)
    np.testing.assert_array_equal(back.positions_m, points)
