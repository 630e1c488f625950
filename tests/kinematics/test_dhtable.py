"""A robot from its D-H table alone (robots/wam.toml): the Pinocchio model built in code.

Checked against Pinocchio-independent math: the D-H products composed by hand, in both
conventions; a modified table equal to the UR5's [dh] against the UR5's URDF; the derived
D-H table of the WAM against its file's; and the robot file's refusals.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import REPO
from reference_kinematics import link_transform as modified_row

from study import load_robot
from study.errors import ConfigError
from study.kinematics import (
    NO_COLLISION_MODEL,
    FeasibilityChecker,
    TableRobot,
    dh_from_chain,
    has_inertias,
    read_spec,
)

POSITION_TOL_M = 1e-12  # the same products in another order
URDF_TOL_M = 1e-9  # against the UR5's URDF (its rpy rounded to 1e-11 rad)
SEED = 21
# Barrett's WAM manual (D1001 AH.00) Table 5, standard D-H; Table 6, the joint limits.
WAM_ALPHA = np.array([-1, 1, -1, 1, -1, 1, 0]) * np.pi / 2
WAM_A = np.array([0, 0, 0.045, -0.045, 0, 0, 0])
WAM_D = np.array([0, 0, 0.55, 0, 0.3, 0, 0.06])
WAM_LOWER = np.array([-2.6, -2.0, -2.8, -0.9, -4.76, -1.6, -3.0])
WAM_UPPER = np.array([2.6, 2.0, 2.8, 3.1, 1.24, 1.6, 3.0])


def standard_row(alpha, a, theta, d):
    """Rz(theta) Dz(d) Dx(a) Rx(alpha), written out (Spong's A_i)."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def product(row, alpha, a, d, q):
    pose = np.eye(4)
    for i in range(len(q)):
        pose = pose @ row(alpha[i], a[i], q[i], d[i])
    return pose


def write_table(folder: Path, name: str, body: str) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(f'name = "{name}"\n{body}', encoding="utf-8")
    return path


def table_text(convention, alpha, a, d, lower, upper, extra=""):
    n = len(alpha)
    return (
        f'[dh_table]\nconvention = "{convention}"\nalpha_rad = {list(map(float, alpha))}\n'
        f"a_m = {list(map(float, a))}\ntheta_rad = {[0.0] * n}\nd_m = {list(map(float, d))}\n"
        f"{extra}[limits]\nlower = {list(map(float, lower))}\nupper = {list(map(float, upper))}\n"
    )


@pytest.fixture(scope="module")
def wam():
    return load_robot("wam")


def test_the_wam_file_is_the_manuals_table(wam):
    assert isinstance(wam, TableRobot) and wam.convention == "standard"
    assert wam.n_joints == 7 and set(wam.joint_kinds) == {"revolute"}
    assert np.array_equal(wam.lower_rad, WAM_LOWER) and np.array_equal(wam.upper_rad, WAM_UPPER)
    assert np.array_equal(wam.model.lowerPositionLimit, WAM_LOWER)
    assert not has_inertias(wam.model)  # no masses given: the compliance model refuses it


def test_the_wam_equals_the_hand_composed_standard_product(wam):
    q = wam.sample_configurations(200, np.random.default_rng(SEED))
    for qi, pose in zip(q, wam.tool_pose(q), strict=True):
        expected = product(standard_row, WAM_ALPHA, WAM_A, WAM_D, qi)
        assert np.allclose(pose, expected, rtol=0, atol=POSITION_TOL_M)


def test_the_modified_table_of_the_wam_is_the_same_arm(wam, tmp_path):
    # standard -> modified: alpha_{i-1}, a_{i-1} move down a row; theta_i, d_i stay; the
    # last row's a_7, alpha_7 (both 0) would be the tool transform
    alpha, a = np.r_[0.0, WAM_ALPHA[:-1]], np.r_[0.0, WAM_A[:-1]]
    path = write_table(
        tmp_path, "wam_modified", table_text("modified", alpha, a, WAM_D, WAM_LOWER, WAM_UPPER)
    )
    modified = load_robot(path)
    q = wam.sample_configurations(200, np.random.default_rng(SEED + 1))
    poses = modified.tool_pose(q)
    for qi, pose in zip(q, poses, strict=True):
        assert np.allclose(pose, product(modified_row, alpha, a, WAM_D, qi), atol=POSITION_TOL_M)
    assert np.allclose(poses, wam.tool_pose(q), rtol=0, atol=POSITION_TOL_M)


def test_a_modified_table_equal_to_the_ur5s_reproduces_its_urdf(tmp_path):
    ur5 = load_robot("ur5")
    table = ur5.dh
    body = table_text(
        "modified", table.alpha_rad, table.a_m, table.d_m, ur5.lower_rad, ur5.upper_rad
    )
    robot = load_robot(write_table(tmp_path, "ur5_table", body))
    assert robot.n_joints == 6
    q = ur5.sample_configurations(500, np.random.default_rng(SEED + 2))
    gap = np.linalg.norm(robot.tool_position(q) - ur5.tool_position(q), axis=1)
    assert gap.max() < URDF_TOL_M


def test_base_and_tool_transforms_and_a_prismatic_joint(tmp_path):
    extra = (
        'kinds = ["revolute", "prismatic"]\njoints = ["turn", "slide"]\n'
        "base_xyz_m = [0.1, 0.2, 0.3]\nbase_rpy_rad = [0.0, 0.0, 0.5]\n"
        "tool_xyz_m = [0.0, 0.0, 0.05]\n"
    )
    body = table_text(
        "standard", [np.pi / 2, 0.0], [0.2, 0.0], [0.4, 0.1], [-3, 0], [3, 0.5], extra
    )
    robot = load_robot(write_table(tmp_path, "rp", body))
    assert robot.joint_kinds == ("revolute", "prismatic") and robot.joint_names == ["turn", "slide"]
    base = np.eye(4)
    base[:3, :3], base[:3, 3] = pin.rpy.rpyToMatrix(0.0, 0.0, 0.5), [0.1, 0.2, 0.3]
    tool = np.eye(4)
    tool[2, 3] = 0.05
    for q in ([0.3, 0.2], [-1.0, 0.45]):
        expected = (
            base
            @ standard_row(np.pi / 2, 0.2, q[0], 0.4)
            @ standard_row(0.0, 0.0, 0.0, 0.1 + q[1])
            @ tool
        )
        assert np.allclose(robot.tool_pose(np.array(q)), expected, atol=POSITION_TOL_M)


def test_the_derived_dh_table_of_the_wam_is_its_files_modified(wam):
    derived = dh_from_chain(wam)
    assert np.allclose(derived.alpha_rad, np.r_[0.0, WAM_ALPHA[:-1]], atol=1e-12)
    assert np.allclose(derived.a_m, np.r_[0.0, WAM_A[:-1]], atol=1e-12)
    assert np.allclose(derived.theta_rad, 0.0, atol=1e-12)
    assert np.allclose(derived.d_m, WAM_D, atol=1e-12)
    assert np.allclose(derived.dh0_in_base, np.eye(4), atol=1e-12)
    assert np.allclose(derived.tool_in_last, np.eye(4), atol=1e-12)


def test_self_collision_is_not_checked_without_a_collision_model(wam):
    checker = FeasibilityChecker(wam)
    assert not checker.self_collision
    assert NO_COLLISION_MODEL in checker.description
    q = wam.sample_configurations(50, np.random.default_rng(SEED))
    assert checker.feasible(q).all()  # in the limits: nothing else is tested
    outside = q.copy()
    outside[:, 3] = WAM_LOWER[3] - 0.01
    assert not checker.feasible(outside).any()


def test_the_ur10_loads_and_its_feasibility_generates_the_disabled_pairs():
    ur10 = load_robot("ur10")
    assert ur10.name == "ur10" and read_spec("ur10").urdf_path.name == "ur10_robot.urdf"
    checker = FeasibilityChecker(ur10)
    assert checker.srdf is None and "no SRDF" in checker.description
    q = ur10.sample_configurations(400, np.random.default_rng(SEED))
    report = checker.check(q, short_circuit=False)
    # some uniform draws fold the arm into itself, most do not (the UR5's SRDF: 14 %)
    assert 0.02 < report.self_collision.mean() < 0.4
    folded = np.array([[0.0, -1.57, 3.0, 0.0, 0.0, 0.0]])  # the forearm into the upper arm
    assert checker.check(folded, short_circuit=False).self_collision.all()


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (
            "[dh_table]\nconvention = 'standard'\nalpha_rad = [0.0]\na_m = [0.0]\ntheta_rad = [0.0]\n"
            "d_mm = [0.0]\n[limits]\nlower = [-1.0]\nupper = [1.0]\n",
            "[dh_table]: unknown key 'd_mm'; did you mean 'd_m'?",
        ),
        (
            "[dh_table]\nconvention = 'craig'\nalpha_rad = [0.0]\na_m = [0.0]\ntheta_rad = [0.0]\n"
            "d_m = [0.0]\n[limits]\nlower = [-1.0]\nupper = [1.0]\n",
            "[dh_table]: key 'convention': expected one of standard, modified, found 'craig'",
        ),
        (
            "[dh_table]\nconvention = 'standard'\nalpha_rad = [0.0, 0.0]\na_m = [0.0]\n"
            "theta_rad = [0.0, 0.0]\nd_m = [0.0, 0.0]\n[limits]\nlower = [-1.0, -1.0]\nupper = [1.0, 1.0]\n",
            "[dh_table]: key 'a_m' must be a list of 2 finite numbers, found [0.0]",
        ),
        (
            "[dh_table]\nconvention = 'standard'\nalpha_rad = [0.0]\na_m = [0.0]\ntheta_rad = [0.0]\n"
            "d_m = [0.0]\n",
            "[limits] with lower and upper is required for a D-H table",
        ),
    ],
)
def test_a_bad_table_is_refused_in_one_line(tmp_path, body, message):
    path = write_table(tmp_path, "bad", body)
    with pytest.raises(ConfigError) as caught:
        load_robot(path)
    assert message in str(caught.value) and "\n" not in str(caught.value)
    assert str(path) in str(caught.value)


def test_the_shipped_files_state_their_sources():
    text = (REPO / "robots" / "wam.toml").read_text(encoding="utf-8")
    assert "D1001" in text and "Table 5" in text and "Table 6" in text
    assert "example-robot-data" in (REPO / "robots" / "ur10.toml").read_text(encoding="utf-8")
