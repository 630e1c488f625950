"""``study simulate`` and ``study plan`` on serial arms from their URDF (z1: 6R, tiago: 8 joints).

The hidden truth is the serial model with seeded joint-placement errors
(:func:`study.simulation.make_truth`), rebuilt here from its spec to judge a calibration:
the fit's error against the truth on fresh poses is a multiple of the noise floor
σ·√(p/3n) per axis. Same seed, same bytes. Bad input: one line, exit status 2, nothing written.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import run_cli

from study.kinematics import FeasibilityChecker, load_robot
from study.simulation import default_truth, make_truth

PLAN = ["plan", "--poses", "20", "--candidates", "500", "--seed", "3"]
CALIBRATE = ["--model", "complete", "--method", "lm", "--cv", "0", "--quiet"]
KNOWN = ["--measurement-frame", "known", "--tool-point", "known"]


def _rows(path) -> np.ndarray:
    return np.array(
        [[float(v) for v in line.split(",")] for line in path.read_text().splitlines()[1:]]
    )


def _bad(done, *names: str) -> None:
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert "Traceback" not in done.stderr
    for name in names:
        assert name in lines[0], done.stderr


def test_z1_simulated_complete_calibration_reaches_the_noise_floor(tmp_path):
    from study.export import load_calibration

    n, noise_mm = 120, 0.1
    simulate = ["simulate", "--robot", "z1", "--poses", str(n), "--noise-mm", str(noise_mm)]
    run_cli([*simulate, "--seed", "5", "--out", "m.csv"], tmp_path, check=True)
    args = ["calibrate", "--robot", "z1", "--measurements", "m.csv", "--out", "cal"]
    run_cli(args + CALIBRATE + KNOWN, tmp_path, check=True)
    robot, model, x = load_calibration(tmp_path / "cal")
    truth = make_truth(robot, default_truth(robot), np.random.default_rng(0))
    q = robot.sample_configurations(300, np.random.default_rng(99))
    after = model.positions(q, x) - truth.tool_position(q)
    before = robot.tool_position(q) - truth.tool_position(q)
    floor_m = noise_mm * 1e-3 * np.sqrt(model.n / (3 * n))  # per axis, σ·√(p/3n)
    assert np.sqrt(np.mean(before**2)) > 30 * floor_m  # the errors were there to be found
    assert np.sqrt(np.mean(after**2)) < 2 * floor_m  # about 1.2 floors


@pytest.mark.parametrize("robot", ["z1", "tiago"])
def test_serial_simulate_same_seed_same_bytes(tmp_path, robot):
    base = ["simulate", "--robot", robot, "--poses", "25", "--noise-mm", "0.05"]
    for name, seed in (("a.csv", "4"), ("b.csv", "4"), ("c.csv", "5")):
        run_cli([*base, "--seed", seed, "--out", name], tmp_path, check=True)
    a, b, c = ((tmp_path / name).read_bytes() for name in ("a.csv", "b.csv", "c.csv"))
    assert a == b and a != c
    header = a.decode().splitlines()[0].split(",")
    n = load_robot(robot).n_joints
    assert header == [f"q{j}" for j in range(1, n + 1)] + ["x", "y", "z"]


@pytest.mark.parametrize("name", ["z1", "tiago"])
def test_plan_then_simulate_then_calibrate(tmp_path, name):
    robot = load_robot(name)
    done = run_cli([*PLAN, "--robot", name, "--out", "plan.csv"], tmp_path, check=True)
    assert "ga: targets_mm" in done.stdout
    lines = (tmp_path / "plan.csv").read_text().splitlines()
    assert lines[0] == ",".join(f"q{j}" for j in range(1, robot.n_joints + 1))
    q = _rows(tmp_path / "plan.csv")
    assert q.shape == (20, robot.n_joints) and FeasibilityChecker(robot).feasible(q).all()
    summary = json.loads((tmp_path / "plan.json").read_text())
    m = summary["methods"]
    assert m["ga"]["targets_mm"] <= m["greedy+exchange"]["targets_mm"] <= m["greedy"]["targets_mm"]
    assert m["greedy"]["targets_mm"] < m["random"]["targets_mm"]  # planned beats random
    assert set(m["ga"]["sigma_mm"]) == {"mid"}
    assert FeasibilityChecker(robot).self_collision
    assert "self-collision (coal" in summary["feasibility"]
    assert ("no SRDF" in summary["feasibility"]) == (name == "tiago")  # generated pairs
    noise_mm = 0.02
    simulate = ["simulate", "--robot", name, "--poses-from", "plan.csv"]
    run_cli([*simulate, "--noise-mm", str(noise_mm), "--out", "m.csv"], tmp_path, check=True)
    measured = _rows(tmp_path / "m.csv")
    assert np.array_equal(measured[:, : robot.n_joints], q)
    args = ["calibrate", "--robot", name, "--measurements", "m.csv", "--out", "cal"]
    run_cli(args + CALIBRATE + KNOWN, tmp_path, check=True)
    report = json.loads((tmp_path / "cal" / "report.json").read_text())
    # the residuals, corrected for the parameters fitted, estimate the device's noise
    assert 0.5 * noise_mm < report["noise_mm_per_axis_estimated"] < 1.5 * noise_mm


def test_serial_plan_same_seed_same_bytes(tmp_path):
    for out in ("a.csv", "b.csv"):
        run_cli([*PLAN, "--robot", "z1", "--out", out], tmp_path, check=True)
    for first, second in (("a.csv", "b.csv"), ("a.json", "b.json")):
        assert (tmp_path / first).read_bytes() == (tmp_path / second).read_bytes(), first


@pytest.mark.parametrize(
    ("robot", "plan", "names"),
    [
        (
            "tiago",
            "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n",
            ("bad.csv line 1", "q1,q2,q3,q4,q5,q6,q7,q8"),
        ),
        ("z1", "q1,q2,q3,q4,q5,q6,q7,q8\n0,1,-1,0,0,0,0,0\n", ("bad.csv line 1", "6 joints")),
        ("z1", "q1,q2,q3,q4,q5,q6\n0,1,-1,0,0\n", ("bad.csv line 2", "expected 6 joint")),
        (
            "z1",
            "q1,q2,q3,q4,q5,q6\n0,1,1,0,0,0\n",
            ("bad.csv line 2, column 'q3': found 1", "z1's limits", "joint 'joint3'"),
        ),
    ],
)
def test_serial_simulate_bad_plan(tmp_path, robot, plan, names):
    (tmp_path / "bad.csv").write_text(plan)
    args = ["simulate", "--robot", robot, "--poses-from", "bad.csv", "--out", "m.csv"]
    _bad(run_cli(args, tmp_path), *names)
    assert not (tmp_path / "m.csv").exists()


@pytest.mark.parametrize(
    ("truth", "names"),
    [
        ("offsets", ("truth 'offsets'", "no D-H table", "placement-errors")),
        ("factory:tungkw", ("truth 'factory:tungkw'", "placement-errors")),
        ("placement-errors:size=2", ("unknown setting 'size'",)),
        ("placement-errors:length_mm=-1", ("length_mm must be >= 0",)),
        ("placement-errors:seed=1.5", ("seed must be a whole number",)),
    ],
)
def test_serial_simulate_bad_truth(tmp_path, truth, names):
    args = ["simulate", "--robot", "z1", "--truth", truth, "--out", "m.csv"]
    _bad(run_cli(args, tmp_path), *names)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["--robot", "z1", "--targets-mm", "A=4000,0,200"], ("target A", "unreachable by the z1")),
        (["--robot", "z1", "--poses", "5"], ("--poses 5", "23 identifiable parameters")),
    ],
)
def test_serial_plan_bad_input(tmp_path, args, names):
    done = run_cli(
        ["plan", "--poses", "12", "--candidates", "300", *args, "--out", "p.csv"], tmp_path
    )
    _bad(done, *names)
    assert list(tmp_path.iterdir()) == []
