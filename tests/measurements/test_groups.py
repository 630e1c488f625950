"""Posture groups against the training postures: repeated, new, out of range (FIGAROH's)."""

from __future__ import annotations

import numpy as np
from helpers import data_file, needs_data

from study import load_robot
from study.measurements import (
    POSTURE_GROUPS,
    RANGE_MARGIN,
    REPEAT_TOL,
    group_rms_mm,
    posture_groups,
    read_measurements,
)

TRAINING = "figaroh_tiago_mocap_training_2021-11-30.csv"
VALIDATION = "figaroh_tiago_mocap_validation_2021-11-26.csv"


def test_each_group_at_its_edges():
    training = np.array([[0.0, 0.0, 0.0], [1.0, -1.0, 0.2]])
    q = np.array(
        [
            [REPEAT_TOL * 0.99, -REPEAT_TOL * 0.99, 0.0],  # every joint within the tolerance
            [REPEAT_TOL * 1.01, 0.0, 0.0],  # one joint just past it: new
            [0.5, -0.5, 0.1],  # between the postures
            [1.0 + RANGE_MARGIN * 0.99, -1.0, 0.2],  # inside the widened range
            [1.0 + RANGE_MARGIN * 1.01, -1.0, 0.2],  # past it
            [0.5, -0.5, -RANGE_MARGIN * 1.01],  # the last joint below its range
        ]
    )
    assert posture_groups(training, q).tolist() == [
        "repeated",
        "new",
        "new",
        "new",
        "out of range",
        "out of range",
    ]
    assert posture_groups(training, training).tolist() == ["repeated"] * 2


def test_rms_per_group():
    groups = np.array(["repeated", "out of range", "repeated"])
    rms = group_rms_mm(groups, np.array([1.0, 5.0, 7.0]))
    assert list(rms) == list(POSTURE_GROUPS)
    assert rms == {"repeated": 5.0, "new": None, "out of range": 5.0}


@needs_data(TRAINING, VALIDATION)
def test_figaroh_validation_session_counts():
    robot = load_robot("tiago")

    def read(name):
        return read_measurements(
            data_file(name), mapping="figaroh_tiago", robot=robot, frame="device"
        )

    groups = posture_groups(read(TRAINING).q, read(VALIDATION).q)
    counts = [int(np.sum(groups == g)) for g in POSTURE_GROUPS]
    assert counts == [37, 16, 9]  # as bench_tiago and the README report them
