"""Shared fixtures: the UR5 from local files, seeded generators, simulated measurements."""

from __future__ import annotations

import numpy as np
import pytest

from study import load_robot
from study.cell import MeasuringDevice, make_truth
from study.measurements import Measurements


@pytest.fixture(scope="session")
def robot():
    return load_robot("ur5")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def simulate(robot, truth_spec="offsets", poses=50, noise_m=2e-5, seed=0, outlier_fraction=0.0):
    """Measurements of a hidden true robot, and the truth."""
    truth = make_truth(robot, truth_spec, np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 1)
    q = robot.sample_configurations(poses, rng)
    device = MeasuringDevice(noise_m=noise_m, outlier_fraction=outlier_fraction)
    positions, _, outliers = device.measure(truth.tool_pose(q), rng)
    return Measurements.from_arrays(q, positions, source="<test>"), truth, outliers


def fresh_rms_mm(robot, truth, result, n=300, seed=99):
    """RMS over fresh noise-free configurations of |true − calibrated| tool position, mm."""
    q = robot.sample_configurations(n, np.random.default_rng(seed))
    calibrated = robot.tool_position(q, model=result.model.pinocchio_model(result.x))
    return float(np.sqrt(np.mean(np.sum((calibrated - truth.tool_position(q)) ** 2, axis=1)))) * 1e3
