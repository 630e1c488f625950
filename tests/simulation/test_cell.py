"""The simulated cell: true robots from offsets and from real factory calibrations."""

import numpy as np
import pytest
from helpers import needs_data

from study.errors import ConfigError
from study.kinematics import (
    UR5_DEFAULT_KINEMATICS,
    UR5_STANDARD_DH,
    chain_in_dh_frames,
    standard_dh_chain,
    ur_yaml_chain,
)
from study.simulation import FACTORY_FILES, MeasuringDevice, make_truth

POSITION_TOL_M = 1e-9


@pytest.mark.parametrize(
    "nominal", [ur_yaml_chain(UR5_DEFAULT_KINEMATICS), standard_dh_chain(**UR5_STANDARD_DH)]
)
def test_nominal_chains_equal_the_nominal_robot(robot, rng, nominal):
    links, tool = chain_in_dh_frames(robot, nominal, nominal)
    model = robot.model_with_links(links, tool)
    q = robot.sample_configurations(100, rng)
    np.testing.assert_allclose(
        robot.tool_pose(q, model=model), robot.tool_pose(q), atol=POSITION_TOL_M
    )


@pytest.mark.parametrize(
    "name",
    [pytest.param(name, marks=needs_data(file)) for name, file in sorted(FACTORY_FILES.items())],
)
def test_factory_calibrations_miss_like_a_real_ur5(robot, name):
    truth = make_truth(robot, f"factory:{name}", np.random.default_rng(0))
    q = robot.sample_configurations(500, np.random.default_rng(1))
    miss_mm = np.linalg.norm(truth.tool_position(q) - robot.tool_position(q), axis=1) * 1e3
    assert 1.0 < miss_mm.mean() < 3.5 and miss_mm.max() < 10


def test_offsets_truth_is_seeded(robot):
    a = make_truth(robot, "offsets:length_mm=0.5,angle_deg=0.05", np.random.default_rng(4))
    b = make_truth(robot, "offsets:length_mm=0.5,angle_deg=0.05", np.random.default_rng(4))
    np.testing.assert_array_equal(a.offsets.to_vector(), b.offsets.to_vector())


@pytest.mark.parametrize(
    "spec", ["factory:nope", "offsets:sigma=1", "offsets:length_mm=-1", "random"]
)
def test_bad_truth_specs(robot, spec):
    with pytest.raises(ConfigError):
        make_truth(robot, spec, np.random.default_rng(0))


def test_device_noise_and_outliers(robot, rng):
    q = robot.sample_configurations(400, rng)
    poses = robot.tool_pose(q)
    positions, _, outliers = MeasuringDevice(
        noise_m=1e-4, outlier_fraction=0.05, outlier_m=5e-3
    ).measure(poses, rng)
    error = positions - poses[:, :3, 3]
    clean = np.delete(error, outliers, axis=0)
    assert len(outliers) == 20
    assert np.std(clean) == pytest.approx(1e-4, rel=0.1)
    assert np.all(np.linalg.norm(error[outliers], axis=1) > 4e-3)
