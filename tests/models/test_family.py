"""One model family: every parameterization implements BaseParameterization, shared logic once.

The D-H table's member (:class:`Parameterization`) and the chain's members
(:class:`ChainParameterization`, :class:`ChainDHParameterization`) differ only in the
arm's errors; the measurement frame, the marker, the search scales, the CasADi graph and
the Kabsch start are the base's, and the same arm gets the same frame and marker from
every member.
"""

from __future__ import annotations

import numpy as np
import pytest

from study import load_robot
from study.errors import IdentificationError
from study.measurements import Measurements
from study.models import MEMBERS as PROTOCOL
from study.models import (
    BaseParameterization,
    ChainDHParameterization,
    ChainParameterization,
    KinematicModel,
    Parameterization,
    SerialParameterization,
    model_family,
)

MEMBERS = (Parameterization, ChainParameterization, ChainDHParameterization)
#: What the base writes once and no member may write again.
SHARED = (
    "frame_factors",
    "marker_factors",
    "marker_frame",
    "start",
    "symbolic_pose",
    "symbolic",
    "casadi_at",
    "numpy_batch",
    "positions",
    "jacobians",
    "prior_sigma",
    "registration",
    "pinocchio_model",
    "measurement_frame_pose",
)


@pytest.mark.parametrize("member", MEMBERS)
def test_every_member_implements_the_base_and_writes_no_shared_part_again(member):
    assert issubclass(member, BaseParameterization)
    assert [name for name in SHARED if name in vars(member)] == []


def test_the_former_chain_name_is_the_chain_member():
    assert SerialParameterization is ChainParameterization


def _members_of(robot_name: str) -> list[BaseParameterization]:
    robot = load_robot(robot_name)
    start = np.eye(4)
    start[:3, 3] = (0.3, -0.2, 0.1)
    return [
        Parameterization(robot, "dh", start, "unknown", "unknown"),
        ChainParameterization(robot, "unknown", "unknown", start),
        ChainDHParameterization(robot, "unknown", "unknown", start),
    ]


def test_every_member_gives_the_same_arm_the_same_frame_and_marker():
    """On a UR5, the three members' frame and marker: the same names, scales and pose."""
    members = _members_of("ur5")
    frame_x = np.array([1e-3, -2e-3, 3e-3, 1e-3, 2e-3, -1e-3])
    poses, scales = [], []
    for model in members:
        assert model.registration() == ["tool_x_m", "tool_y_m", "tool_z_m", *model.names[-6:]]
        assert model.names[-6:] == tuple(
            f"frame_{a}" for a in ("dx_m", "dy_m", "dz_m", "rx_rad", "ry_rad", "rz_rad")
        )
        x = np.zeros(model.n)
        x[-6:] = frame_x
        poses.append(model.measurement_frame_pose(x))
        sigma = model.prior_sigma(1e-3, 1e-3)
        scales.append(sigma[[model.names.index(n) for n in model.registration()]])
    for pose, scale in zip(poses[1:], scales[1:], strict=True):
        assert np.array_equal(pose, poses[0]) and np.array_equal(scale, scales[0])
    assert np.all(scales[0][:3] == 0.1)  # the marker's scale, not the arm's 1 mm


def test_every_member_predicts_the_same_points_for_the_same_frame_and_marker(rng):
    """With the arm nominal, the frame and the marker move every member's point alike."""
    members = _members_of("ur5")
    q = rng.uniform(-np.pi, np.pi, (5, 6))
    points = []
    for model in members:
        x = np.zeros(model.n)
        x[model.marker_index : model.marker_index + 3] = (0.01, -0.02, 0.03)
        x[-6:] = (1e-3, -2e-3, 3e-3, 1e-3, 2e-3, -1e-3)
        points.append(model.positions(q, x))
        assert np.allclose(model.batch(q)(x[None])[0], points[-1], rtol=0, atol=1e-12)
    for other in points[1:]:
        assert np.allclose(other, points[0], rtol=0, atol=1e-9)


@pytest.mark.parametrize("robot_name", ["ur5", "tiago"])
def test_the_kabsch_start_of_every_family_names_the_file(robot_name):
    """Points on one line: the chain's models name the file as the D-H table's do."""
    robot = load_robot(robot_name)
    q = np.zeros((4, robot.n_joints))
    line = np.outer(np.arange(4.0), [1.0, 0.0, 0.0])
    rows = Measurements(q=q, positions_m=line, source="line.csv")
    family = model_family(robot)
    name = "complete" if family.name == "dh" else "registration"
    with pytest.raises(IdentificationError, match=r"^line\.csv: the measurement frame's start"):
        family.build(robot, rows, name, "unknown", "unknown")


def test_the_chain_axis_offsets_follow_the_joint_kinds():
    """TIAGo's torso is prismatic: its offset is a shift along the axis (dz, Δd)."""
    tiago = load_robot("tiago")
    chain = ChainParameterization(tiago).axis_offsets()
    assert chain[0] == "torso_lift_joint_dz_m" and chain[1].endswith("_rz_rad")
    assert all(name in ChainParameterization(tiago).names for name in chain)


def test_every_member_is_a_kinematic_model():
    for model in _members_of("ur5"):
        assert isinstance(model, KinematicModel), type(model).__name__
        missing = [m for m in PROTOCOL if not hasattr(type(model), m) and m not in vars(model)]
        assert missing == [], (type(model).__name__, missing)


@pytest.mark.parametrize("robot_name", ["ur5", "z1"])
@pytest.mark.parametrize("kind", ["dh", "complete"])
def test_the_dh_member_s_numpy_points_are_its_casadi_graph_s(robot_name, kind, rng):
    """Away from the compiled kernel the D-H member's points come from the NumPy chain, and
    its Jacobians from the frames' geometric columns (``_dh_batch``): both equal the CasADi
    graph's to rounding."""
    robot = load_robot(robot_name)
    model = Parameterization(robot, kind, measurement_frame="unknown", tool_point="unknown")
    q = robot.sample_configurations(40, rng)
    x = rng.normal(0.0, 2e-3, model.n)
    at, graph = model.at(q), model.casadi_at(q)
    np.testing.assert_allclose(at.positions(x), graph.positions(x), rtol=0, atol=1e-12)
    np.testing.assert_allclose(at.jacobians(x), graph.jacobians(x), rtol=0, atol=1e-12)
