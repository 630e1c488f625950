"""The UR10e description: its URDF against its published D-H, and the real FIGAROH file."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import SHARED_DATA, needs_data

from study import load_robot
from study.kinematics import check_urdf, frame_poses, standard_dh_chain
from study.measurements import read_measurements

POSITION_TOL_M = 1e-9
ANGLE_TOL_RAD = 1e-9
LIMIT_TOL_RAD = 1e-12
CONFIGURATIONS = 1000
SEED = 20240611
# UR's published UR10e standard D-H, m and rad.
UR10E_STANDARD_DH = {
    "a": (0, -0.6127, -0.57155, 0, 0, 0),
    "d": (0.1807, 0, 0, 0.17415, 0.11985, 0.11655),
    "alpha": (np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0),
    "theta": (0, 0, 0, 0, 0, 0),
}
# The masses of the UR10e's six moving links, kg, as UR publishes them with its D-H
# parameters ("DH parameters for calculations of kinematics and dynamics", UR10e).
UR10E_LINK_MASSES_KG = (7.369, 13.051, 3.989, 2.1, 1.98, 0.615)
MASS_TOL_KG = 1e-9  # the URDF copies the published figures

FIGAROH_FILE = SHARED_DATA / "figaroh_ur10e_calibration.csv"
needs_figaroh = needs_data(FIGAROH_FILE.name)


@pytest.fixture(scope="module")
def ur10e():
    return load_robot("ur10e")


def rotation_angle(a, b):
    return float(np.linalg.norm(pin.log3(a.T @ b)))


def standard_dh_pose(chain, q):
    pose = np.eye(4)
    for link, angle in zip(chain.links, q, strict=True):
        turn = np.eye(4)
        turn[:3, :3] = pin.rpy.rpyToMatrix(0.0, 0.0, float(angle))
        pose = pose @ link @ turn
    return pose @ chain.tool


def test_loads_with_the_ur5_structure(ur10e):
    ur5 = load_robot("ur5")
    assert ur10e.name == "ur10e"
    assert ur10e.joint_names == ur5.joint_names
    assert {f.name for f in ur10e.model.frames} == {f.name for f in ur5.model.frames}
    assert (ur10e.base_frame, ur10e.tool_frame) == ("base", "tool0")
    assert check_urdf(ur10e.spec.urdf_path, ur10e.spec.package_dirs) == []  # no meshes


def test_base_frame_is_base_link_rotated_by_pi(ur10e):
    base_link = ur10e.model.frames[ur10e.model.getFrameId("base_link")].placement.homogeneous
    np.testing.assert_allclose(
        ur10e.base_in_world, base_link @ np.diag([-1.0, -1.0, 1.0, 1.0]), atol=1e-12
    )


def test_dh_chain_equals_urdf_tool0(ur10e):
    q = ur10e.sample_configurations(CONFIGURATIONS, np.random.default_rng(SEED))
    from_urdf = ur10e.tool_pose(q)
    for qi, pose in zip(q, from_urdf, strict=True):
        chain = frame_poses(ur10e.dh, qi)[-1] @ ur10e.tool_in_flange
        assert np.linalg.norm(chain[:3, 3] - pose[:3, 3]) < POSITION_TOL_M
        assert rotation_angle(chain[:3, :3], pose[:3, :3]) < ANGLE_TOL_RAD


def test_urdf_realises_the_published_standard_dh(ur10e):
    chain = standard_dh_chain(**UR10E_STANDARD_DH)
    q = ur10e.sample_configurations(CONFIGURATIONS, np.random.default_rng(SEED + 1))
    for qi, pose in zip(q, ur10e.tool_pose(q), strict=True):
        expected = standard_dh_pose(chain, qi)
        assert np.linalg.norm(expected[:3, 3] - pose[:3, 3]) < POSITION_TOL_M
        assert rotation_angle(expected[:3, :3], pose[:3, :3]) < ANGLE_TOL_RAD


def test_home_position_is_urs(ur10e):
    a, d = UR10E_STANDARD_DH["a"], UR10E_STANDARD_DH["d"]
    expected = [a[1] + a[2], -(d[3] + d[5]), d[0] - d[4]]
    np.testing.assert_allclose(ur10e.tool_position(np.zeros(6)), expected, atol=POSITION_TOL_M)


def test_joint_limits_and_inertias(ur10e):
    model = ur10e.model
    expected = np.full(6, 2 * np.pi)
    expected[2] = np.pi
    np.testing.assert_allclose(model.upperPositionLimit, expected, atol=1e-9)
    np.testing.assert_allclose(model.lowerPositionLimit, -expected, atol=1e-9)
    masses = [inertia.mass for inertia in model.inertias[1:]]
    np.testing.assert_allclose(masses, UR10E_LINK_MASSES_KG, atol=MASS_TOL_KG)
    for inertia in model.inertias[1:]:
        assert np.all(np.linalg.eigvalsh(inertia.inertia) > 0)
    # Pinocchio puts the fixed base link's mass on the universe: nothing is lost on loading
    import xml.etree.ElementTree as ET

    in_file = [
        float(mass.get("value")) for mass in ET.parse(ur10e.spec.urdf_path).getroot().iter("mass")
    ]
    total = sum(inertia.mass for inertia in model.inertias)
    assert total == pytest.approx(sum(in_file), abs=MASS_TOL_KG)
    assert model.inertias[0].mass > 0  # the base link's


@needs_figaroh
def test_reads_the_real_file_within_joint_limits(ur10e):
    m = read_measurements(FIGAROH_FILE, mapping="figaroh_ur10e", robot=ur10e, frame="device")
    assert len(m) == 23
    assert np.all(np.abs(m.q) <= ur10e.model.upperPositionLimit + LIMIT_TOL_RAD)
