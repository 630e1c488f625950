"""``study compensate`` says when the joints it commands leave the training postures' range.

A UR5 cell measured only near one posture (every joint within 0.25 rad of it): a target
at that posture is commanded inside the range (``new``, no warning); one that needs
joint 1 turned 1 rad further is ``out of range``, and one stderr line names the joint.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import run_cli

from study import load_robot

HOME = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
SPREAD_RAD = 0.25


def _calibrated_near(folder: Path, centre: np.ndarray) -> Path:
    """``folder`` with ``cal``: a complete fit of 40 simulated postures within SPREAD_RAD of ``centre``."""
    q = centre + np.random.default_rng(0).uniform(-SPREAD_RAD, SPREAD_RAD, (40, 6))
    lines = ["q1,q2,q3,q4,q5,q6", *(",".join(f"{v:.9f}" for v in row) for row in q)]
    (folder / "plan.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    sim = ["simulate", "--poses-from", "plan.csv", "--seed", "1", "--out", "m.csv"]
    run_cli(sim, folder, True)
    fit = ["calibrate", "--measurements", "m.csv", "--model", "complete", "--method", "lm"]
    run_cli([*fit, "--quiet", "--cv", "0", "--out", "cal"], folder, True)
    return folder


@pytest.fixture(scope="module")
def cell(tmp_path_factory) -> Path:
    return _calibrated_near(tmp_path_factory.mktemp("near_home"), HOME)


def _compensate(folder: Path, q: np.ndarray):
    pose = load_robot("ur5").tool_pose(q)
    target = ",".join(f"{v:.6f}" for v in pose[:3, 3])
    rpy = ",".join(f"{v:.6f}" for v in np.degrees(pin.rpy.matrixToRpy(pose[:3, :3])))
    args = ["compensate", "--calibration", "cal", f"--target={target}", f"--rpy={rpy}"]
    done = run_cli(args, folder, True)
    return json.loads(done.stdout), done.stderr


def test_a_target_the_postures_cover_gets_no_warning(cell: Path):
    answer, stderr = _compensate(cell, HOME)
    assert answer["posture_group"] == "new", answer
    assert "training postures' range" not in stderr + json.dumps(answer["notes"])


def test_a_target_beyond_the_postures_is_warned_about(cell: Path):
    q = HOME + np.array([1.0, 0, 0, 0, 0, 0])
    answer, stderr = _compensate(cell, q)
    assert answer["posture_group"] == "out of range", answer
    line = "study compensate: warning: the commanded joints leave the training postures' range: "
    line += f"shoulder_pan_joint at {np.degrees(answer['q_calibrated_rad'][0]):.4g} deg"
    assert line in stderr, stderr
    assert stderr.count("training postures' range") == 1
    assert any("extrapolates" in note for note in answer["notes"])


#: Joint 1 turned 0.5 rad, then a turn lower: its twin 2π up, 0.5 rad, puts the tool there too.
TURNED = HOME + np.array([0.5 - 2 * np.pi, 0, 0, 0, 0, 0])


@pytest.fixture(scope="module")
def turned_cell(tmp_path_factory) -> Path:
    """Measured only near TURNED (joint 1 near −5.8 rad, as the UR10 series C's −5.4..−3.1)."""
    return _calibrated_near(tmp_path_factory.mktemp("turned"), TURNED)


def test_the_ik_stays_on_the_branch_the_postures_were_measured_on(turned_cell: Path):
    """Seeded at the nearest training posture: joint 1 near −5.8 rad, not its twin at 0.5."""
    answer, stderr = _compensate(turned_cell, TURNED)
    assert answer["posture_group"] == "new", answer
    assert "training postures' range" not in stderr
    # the calibrated answer differs from TURNED by the calibration's correction only
    assert np.max(np.abs(np.array(answer["q_calibrated_rad"]) - TURNED)) < 0.01, answer
    # the nominal answer is TURNED itself, to the target's printed µm (f"{v:.6f}" m)
    np.testing.assert_allclose(answer["q_nominal_rad"], TURNED, atol=1e-5)
