"""Rank, unseen parameters and combinations of the identification Jacobian."""

import numpy as np

from study.calibration import analyse
from study.kinematics import parameter_names
from study.models import SymbolicModel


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


def test_pivot_order_is_lapacks_without_ties():
    import scipy.linalg

    from study.calibration import pivot_order

    rng = np.random.default_rng(7)
    for rows, columns in ((200, 24), (30, 42), (5, 8)):
        matrix = rng.normal(size=(rows, columns)) * rng.uniform(0.1, 10.0, columns)
        _, _, lapack = scipy.linalg.qr(matrix, mode="economic", pivoting=True)
        kept = min(rows, columns)  # past the rank, the order is of round-off
        np.testing.assert_array_equal(pivot_order(matrix)[:kept], lapack[:kept])


def test_of_equal_columns_the_first_is_fitted(robot, rng):
    # an unseen combination's columns are equal once scaled: the member listed first is fitted
    base = rng.normal(size=(60, 4))
    jacobian = np.column_stack([base[:, 0], 2 * base[:, 1], base[:, 2:], -base[:, 1] / 3])
    report = analyse(jacobian, ["a", "b", "c", "d", "e"])
    assert report.rank == 4 and report.unidentifiable == ("e",)
    swapped = jacobian[:, [0, 4, 2, 3, 1]]
    assert analyse(swapped, ["a", "e", "c", "d", "b"]).unidentifiable == ("b",)
    # the UR5: of each unseen combination, the first-listed parameter stays in the fit
    assert ur5_report(robot, rng).unidentifiable == (
        "d_theta_rad[4]",
        "d_theta_rad[5]",
        "d_d_m[2]",
        "d_d_m[3]",
        "d_d_m[4]",
    )


def test_identifiable_set_has_the_full_rank(robot):
    # on each kind of Jacobian the calibrations use, the chosen columns alone carry the rank
    from helpers import simulate

    from study.calibration import stacked_jacobian
    from study.models import WithOrientation, build_model

    for kind, frame in (("dh", "known"), ("complete", "known"), ("complete", "unknown")):
        measurements, _, _ = simulate(robot, "factory-like:seed=1", poses=30, seed=1)
        model = build_model(robot, measurements, kind, frame, frame)
        for fitted in (model, WithOrientation(model, 0.05)) if frame == "known" else (model,):
            jacobian = stacked_jacobian(fitted, measurements.q, np.zeros(model.n))
            report = analyse(jacobian, model.names)
            chosen = jacobian[:, report.identifiable] / np.linalg.norm(
                jacobian[:, report.identifiable], axis=0
            )
            singular = np.linalg.svd(chosen, compute_uv=False)
            assert len(report.identifiable) == report.rank
            assert singular[-1] > 1e-6 * singular[0], (kind, frame, fitted)
