"""The paper's D-H-offset model on a serial arm's derived table (SerialDHParameterization)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from study import load_robot
from study.calibration import CalibrationSettings, calibrate, check_identifiable
from study.measurements import Measurements
from study.models import (
    KinematicModel,
    SerialDHParameterization,
    SerialParameterization,
    model_from_description,
    serial_model,
)

LM = CalibrationSettings(method="lm", loss="linear")
#: A frame 5 mm and 0.03 rad off, to make the unknown-frame models' frame term matter.
FRAME_X = np.array([0.005, -0.002, 0.003, 0.03, -0.02, 0.01])


def _model(name: str, frame: str = "unknown", tool: str = "unknown") -> SerialDHParameterization:
    return SerialDHParameterization(load_robot(name), frame, tool)


@pytest.mark.parametrize("name", ["z1", "tiago"])
def test_at_zero_is_pinocchio_and_its_links_rebuild_it(name):
    model = _model(name)
    robot = model.robot
    assert isinstance(model, KinematicModel) and model.n == 4 * robot.n_joints + 9
    q = robot.sample_configurations(8, np.random.default_rng(1))
    assert np.allclose(model.positions(q, np.zeros(model.n)), robot.tool_position(q), atol=1e-12)
    x = np.random.default_rng(2).normal(0, 1e-2, model.n)
    in_base = robot.tool_position(q, model.pinocchio_model(x))
    frame = model.measurement_frame_pose(x)
    rebuilt = in_base @ frame[:3, :3].T + frame[:3, 3]
    assert np.abs(model.positions(q, x) - model.positions(q, np.zeros(model.n))).max() > 1e-3
    assert np.allclose(model.positions(q, x), rebuilt, atol=1e-12)
    assert np.allclose(model.batch(q)(np.stack([x, 2 * x]))[0], rebuilt, atol=1e-12)


@pytest.mark.parametrize("name", ["z1", "tiago"])
def test_jacobian_is_finite_differences(name):
    model = _model(name)
    q = model.robot.sample_configurations(5, np.random.default_rng(3))
    x = np.random.default_rng(4).normal(0, 1e-2, model.n)
    step = 1e-6
    numeric = np.stack(
        [
            (model.positions(q, x + step * e) - model.positions(q, x - step * e)) / (2 * step)
            for e in np.eye(model.n)
        ],
        axis=-1,
    )
    # central differences: truncation ~ step² × a third derivative of a ~1 m lever, round-off
    # ~ 1e-16 m / step
    assert np.allclose(model.jacobians(q, x), numeric, rtol=0, atol=1e-8)


def _complete_error(dh: SerialDHParameterization, x: np.ndarray) -> np.ndarray:
    """The complete model's parameters that give the same chain as the D-H offsets in x.

    Each joint's error is the rigid transform from its nominal link to the offset one,
    written as (dx, dy, dz, rx, ry, rz) with R = Rz(rz) Ry(ry) Rx(rx) (Pinocchio's rpy).
    """
    links, _ = dh.links(x)
    errors = []
    for nominal, link in zip(dh.robot.nominal_links, links, strict=True):
        error = np.linalg.inv(nominal) @ link
        errors += [*error[:3, 3], *pin.rpy.matrixToRpy(error[:3, :3])]
    k = 4 * dh.robot.n_joints
    return np.concatenate([errors, x[k:]])  # the marker and the frame: the same terms


@pytest.mark.parametrize("name", ["z1", "tiago"])
def test_dh_offsets_are_a_particular_complete_error(name):
    dh = _model(name)
    complete = SerialParameterization(dh.robot, "unknown", "unknown")
    x = np.random.default_rng(5).normal(0, 1e-2, dh.n)
    x[-6:] = FRAME_X
    x_complete = _complete_error(dh, x)
    assert complete.names[-9:] == dh.names[-9:]
    q = dh.robot.sample_configurations(10, np.random.default_rng(6))
    assert np.allclose(complete.positions(q, x_complete), dh.positions(q, x), atol=1e-12)


def test_parameters_json_description_rebuilds_the_model():
    dh = _model("tiago", "unknown", "known")
    assert dh.describe() == {
        "kind": "dh",
        "measurement_frame": "unknown",
        "tool_point": "known",
        "n_parameters": 38,
    }
    rebuilt = model_from_description(dh.robot, dh.describe())
    assert isinstance(rebuilt, SerialDHParameterization) and rebuilt.names == dh.names
    q = dh.robot.sample_configurations(4, np.random.default_rng(7))
    x = np.random.default_rng(8).normal(0, 1e-3, dh.n)
    assert np.allclose(rebuilt.positions(q, x), dh.positions(q, x), atol=1e-15)


def test_simulated_dh_calibration_on_z1_recovers_the_offsets():
    """A true D-H offset vector on what the poses see, 0.1 mm noise: found to the noise floor."""
    z1 = load_robot("z1")
    rng = np.random.default_rng(9)
    n, noise_m = 150, 1e-4
    q = z1.sample_configurations(n, rng)
    model = serial_model(
        z1, Measurements.from_arrays(q, z1.tool_position(q)), "dh", "known", "known"
    )
    seen = np.zeros(model.n, bool)
    seen[check_identifiable(model, q, "simulated").identifiable] = True
    assert 15 <= seen.sum() < model.n  # parallel joints 2-4 leave some offsets unseen
    x_true = np.where(seen, rng.normal(0, 1e-3, model.n), 0.0)  # 1 mm and 1 mrad errors
    points = model.positions(q, x_true) + rng.normal(0, noise_m, (n, 3))
    result = calibrate(z1, Measurements.from_arrays(q, points), LM, model=model, progress=False)
    assert np.array_equal(result.identified, seen)
    z = (result.x - x_true)[seen] / result.std[seen]
    assert np.all(np.abs(z) < 5)  # each offset within 5 standard errors
    fresh = z1.sample_configurations(300, rng)
    error = np.linalg.norm(
        model.positions(fresh, result.x) - model.positions(fresh, x_true), axis=1
    )
    before = np.linalg.norm(
        model.positions(fresh, np.zeros(model.n)) - model.positions(fresh, x_true), axis=1
    )
    p = int(seen.sum())
    floor_m = noise_m * np.sqrt(p / (3 * n))  # the per-axis noise floor σ·√(p/3n)
    assert np.sqrt(np.mean(before**2)) > 30 * floor_m  # the errors were there to be found
    assert np.sqrt(np.mean(error**2)) < 1.5 * np.sqrt(3) * floor_m  # |error|: √3 axes
