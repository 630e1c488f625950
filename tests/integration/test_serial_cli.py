"""The command line on a serial arm from its URDF (robots with ``[chain]``, e.g. tiago, z1).

What works is run; what needs a D-H table refuses with one line naming the robot and
what is not supported, exit status 2, and no output written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import run_cli

from study import load_robot
from study.measurements import Measurements
from study.models import serial_model

NOISE_M = 1e-4


def _refused(done, robot: str, what: str) -> None:
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert f"robot {robot!r} is a serial arm" in lines[0] and what in lines[0]
    assert "not supported for serial arms" in lines[0] and "Traceback" not in done.stderr


def _write_csv(path: Path, q: np.ndarray, points_m: np.ndarray) -> Path:
    header = [f"q{i + 1}" for i in range(q.shape[1])] + ["x", "y", "z"]
    rows = [",".join(header)] + [
        ",".join(repr(float(v)) for v in r) for r in np.hstack([q, points_m])
    ]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def tiago_csv(tmp_path_factory):
    """60 simulated TIAGo rows: the tool-frame origin of a robot with joint offsets, in the base."""
    robot = load_robot("tiago")
    rng = np.random.default_rng(7)
    q = robot.sample_configurations(60, rng)
    truth = serial_model(
        robot, Measurements.from_arrays(q, robot.tool_position(q)), "offsets", "known", "known"
    )
    points = truth.positions(q, rng.normal(0, 2e-3, truth.n)) + rng.normal(0, NOISE_M, (60, 3))
    return _write_csv(tmp_path_factory.mktemp("tiago") / "tiago.csv", q, points)


@pytest.mark.parametrize("model", [None, "dh"])
def test_calibrate_dh_refuses_on_a_serial_arm(tmp_path, tiago_csv, model):
    args = ["calibrate", "--robot", "tiago", "--measurements", str(tiago_csv), "--out", "c"]
    done = run_cli(args + ([] if model is None else ["--model", model]), tmp_path)
    _refused(done, "tiago", "--model dh")
    assert "registration, offsets, complete or auto" in done.stderr
    assert not (tmp_path / "c").exists()


@pytest.mark.parametrize(
    ("args", "what"),
    [
        (["check", "--robot", "tiago"], "study check"),
        (["plan", "--robot", "tiago", "--poses", "10", "--out", "p/plan.csv"], "study plan"),
        (
            ["simulate", "--robot", "tiago", "--truth", "offsets", "--out", "s.csv"],
            "study simulate",
        ),
    ],
)
def test_dh_only_commands_refuse_on_a_serial_arm(tmp_path, args, what):
    done = run_cli(args, tmp_path)
    _refused(done, "tiago", what)
    assert list(tmp_path.iterdir()) == []
