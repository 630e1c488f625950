"""A second 6R beyond the URs: the Unitree Z1 (robots/z1.toml, a ``[chain]`` from its URDF)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from study import load_robot
from study.calibration import CalibrationSettings, calibrate
from study.measurements import Measurements
from study.models import serial_model

LM = CalibrationSettings(method="lm", loss="linear")


@pytest.fixture(scope="module")
def z1():
    return load_robot("z1")


def test_chain_is_the_full_urdf_with_the_gripper_locked(z1):
    import example_robot_data

    full = example_robot_data.load("z1").model
    assert z1.n_joints == 6 and set(z1.joint_kinds) == {"revolute"}
    tool = [i for i, f in enumerate(full.frames) if f.name == "gripperStator"]
    base = full.getFrameId("link00")
    data = full.createData()
    q = z1.sample_configurations(20, np.random.default_rng(0))
    for qi, pose in zip(q, z1.tool_pose(q), strict=True):
        q_full = pin.neutral(full)
        q_full[:6] = qi  # joint1..joint6 come first; jointGripper stays at 0
        pin.framesForwardKinematics(full, data, q_full)
        expected = data.oMf[base].inverse().homogeneous @ data.oMf[tool[-1]].homogeneous
        assert np.allclose(pose, expected, atol=1e-12)


def test_simulated_complete_calibration_reaches_the_noise_floor(z1):
    rng = np.random.default_rng(5)
    n, noise_m = 120, 1e-4
    q = z1.sample_configurations(n, rng)
    model = serial_model(
        z1, Measurements.from_arrays(q, z1.tool_position(q)), "complete", "known", "known"
    )
    x_true = rng.normal(0, 1e-3, model.n)  # 1 mm and 1 mrad errors on what is identifiable
    points = model.positions(q, x_true) + rng.normal(0, noise_m, (n, 3))
    result = calibrate(z1, Measurements.from_arrays(q, points), LM, model=model, progress=False)
    fresh = z1.sample_configurations(300, rng)
    before = np.linalg.norm(
        model.positions(fresh, np.zeros(model.n)) - model.positions(fresh, x_true), axis=1
    )
    error = np.linalg.norm(
        model.positions(fresh, result.x) - model.positions(fresh, x_true), axis=1
    )
    floor_m = noise_m * np.sqrt(model.n / n)  # the 3-D noise floor σ·√(p/n)
    assert np.sqrt(np.mean(before**2)) > 10 * floor_m  # the errors were there to be found
    assert np.sqrt(np.mean(error**2)) < 1.5 * floor_m
