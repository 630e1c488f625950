"""Rank, unseen parameters and combinations of the identification Jacobian."""

import numpy as np

from study.dh import parameter_names
from study.errormodel import SymbolicModel
from study.identifiability import analyse


def ur5_report(robot, rng, poses=50):
    q = robot.sample_configurations(poses, rng)
    jacobian = SymbolicModel.for_robot(robot).jacobians(q, np.zeros(24)).reshape(-1, 24)
    return analyse(jacobian, parameter_names())


def test_ur5_position_data_identify_19_of_24(robot, rng):
    report = ur5_report(robot, rng)
    assert report.rank == 19 and len(report.unidentifiable) == 5
    assert "d_theta_rad[5]" in report.unidentifiable
    combos = report.describe_null()
    assert "d_theta_rad[5]" in combos
    # joints 2-4 are parallel: only d2 + d3 + d4 is seen, two differences are not
    d_combos = [
        c for c in report.null_combinations if set(c) <= {"d_d_m[1]", "d_d_m[2]", "d_d_m[3]"}
    ]
    assert len(d_combos) == 2
    for combo in d_combos:
        assert abs(sum(combo.values())) < 1e-6
    assert np.isfinite(report.condition_number) and report.condition_number < 100


def test_null_combinations_are_invisible(robot, rng):
    q = robot.sample_configurations(30, rng)
    jacobian = SymbolicModel.for_robot(robot).jacobians(q, np.zeros(24)).reshape(-1, 24)
    report = analyse(jacobian, parameter_names())
    names = list(parameter_names())
    for combo in report.null_combinations:
        v = np.zeros(24)
        for name, coef in combo.items():
            v[names.index(name)] = coef
        assert np.linalg.norm(jacobian @ v) < 1e-8 * np.linalg.norm(jacobian) * np.linalg.norm(v)


def test_one_configuration_is_rank_deficient(robot):
    q = np.repeat(robot.sample_configurations(1, np.random.default_rng(3)), 20, axis=0)
    jacobian = SymbolicModel.for_robot(robot).jacobians(q, np.zeros(24)).reshape(-1, 24)
    assert analyse(jacobian, parameter_names()).rank == 3
