"""``study plan`` and ``study simulate --poses-from`` through the command line (subprocess).

Bad input: exit status 2, one line on stderr naming the option (or the file and line),
nothing written. Same seed, same bytes.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import run_cli, ur5_target_sigma_mm

from study.kinematics import FeasibilityChecker, load_robot

PLAN = ["plan", "--poses", "12", "--candidates", "300", "--seed", "3"]


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plan")
    done = run_cli([*PLAN, "--out", "plan.csv"], folder, check=True)
    return folder, done


def test_plan_writes_feasible_poses_and_its_figures(planned):
    folder, done = planned
    assert sorted(p.name for p in folder.iterdir()) == ["plan.csv", "plan.json", "plan_front.png"]
    lines = (folder / "plan.csv").read_text().splitlines()
    assert lines[0] == "q1,q2,q3,q4,q5,q6" and len(lines) == 13
    q = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert FeasibilityChecker(load_robot("ur5")).feasible(q).all()
    summary = json.loads((folder / "plan.json").read_text())
    m = summary["methods"]
    assert set(m) == {"ga", "greedy+exchange", "greedy", "random"}
    assert m["ga"]["targets_mm"] <= m["greedy+exchange"]["targets_mm"] <= m["greedy"]["targets_mm"]
    assert m["greedy"]["targets_mm"] < m["random"]["targets_mm"]
    assert set(m["ga"]["sigma_mm"]) == {"A", "B"}
    assert (folder / "plan_front.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "ga: targets_mm" in done.stdout


def test_written_poses_are_the_chosen_ones(planned):
    """plan.csv's poses give the GA's predicted σ at A and B, recomputed from the file alone.

    σ_t² = σ² trace(J_t (JᵀJ)⁻¹ J_tᵀ) on the identifiable columns of the written poses'
    Jacobian (QR with column pivoting of the prior-scaled columns), by a QR solve; the
    random baseline's poses would give several times more.
    """

    from study.planning import PAPER_TARGETS_M

    folder, _ = planned
    rows = (folder / "plan.csv").read_text().splitlines()[1:]
    q = np.array([[float(v) for v in row.split(",")] for row in rows])
    summary = json.loads((folder / "plan.json").read_text())
    sigma_mm, rank = ur5_target_sigma_mm(q)
    written = summary["methods"]["ga"]["sigma_mm"]
    assert rank == summary["identifiable_parameters"]
    assert np.allclose(sigma_mm, [written[k] for k in PAPER_TARGETS_M], rtol=1e-6)


def test_plan_same_seed_same_bytes(planned, tmp_path):
    folder, _ = planned
    run_cli([*PLAN, "--out", "again.csv"], tmp_path, check=True)
    for name, again in (("plan.csv", "again.csv"), ("plan.json", "again.json")):
        assert (tmp_path / again).read_bytes() == (folder / name).read_bytes(), name


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["--poses", "0"], "--poses"),
        (["--poses", "5"], "--poses 5"),  # 25 parameters need 9 poses
        (["--poses", "12", "--candidates", "10"], "--poses 12"),
        (["--poses", "12", "--targets-mm", "A=1,2"], "--targets-mm A"),
        (["--poses", "12", "--targets-mm", "A"], "--targets-mm"),
        (
            ["--poses", "12", "--targets-mm", "A=500,0,100", "--targets-mm", "A=400,0,100"],
            "--targets-mm A",
        ),
        (["--poses", "12", "--criterion", "best"], "--criterion"),
        (["--poses", "12", "--tracker-m", "1,2"], "--tracker-m"),
        (["--poses", "12", "--model", "huge"], "--model"),
    ],
)
def test_plan_bad_input(tmp_path, args, names):
    done = run_cli(["plan", "--candidates", "300", *args, "--out", "p.csv"], tmp_path)
    assert done.returncode == 2, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and names in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
    assert list(tmp_path.iterdir()) == []


def test_plan_refuses_to_replace_without_force(planned):
    folder, _ = planned
    before = (folder / "plan.json").read_bytes()
    done = run_cli([*PLAN, "--seed", "4", "--out", "plan.csv"], folder)
    assert done.returncode == 2 and "--force" in done.stderr
    assert (folder / "plan.json").read_bytes() == before


def test_simulate_measures_at_the_plan(planned, tmp_path):
    folder, _ = planned
    done = run_cli(
        ["simulate", "--poses-from", str(folder / "plan.csv"), "--out", "m.csv"], tmp_path
    )
    assert done.returncode == 0, done.stderr
    measured = (tmp_path / "m.csv").read_text().splitlines()
    plan = (folder / "plan.csv").read_text().splitlines()
    assert [line.split(",")[:6] for line in measured[1:]] == [line.split(",") for line in plan[1:]]


def test_simulate_draws_feasible_poses(tmp_path):
    run_cli(["simulate", "--poses", "40", "--out", "m.csv"], tmp_path, check=True)
    rows = (tmp_path / "m.csv").read_text().splitlines()[1:]
    q = np.array([[float(v) for v in row.split(",")[:6]] for row in rows])
    assert len(q) == 40 and FeasibilityChecker(load_robot("ur5")).feasible(q).all()


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("q1,q2,q3\n0,0,0\n", "line 1"),
        ("q1,q2,q3,q4,q5,q6\n0,-1.5,0,-1.5,0\n", "line 2"),
        ("q1,q2,q3,q4,q5,q6\n0,-1.5,0,-1.5,0,0\n0,-1.5,x,-1.5,0,0\n", "line 3"),
        ("q1,q2,q3,q4,q5,q6\n0,-1.5,0,-1.5,0,nan\n", "line 2, column 'q6': found 'nan'"),
        ("q1,q2,q3,q4,q5,q6\n0,-1.5,0,-1.5,0,0\n0,-1.5,9,-1.5,0,0\n", "line 3"),
        ("q1,q2,q3,q4,q5,q6\n", "no poses"),
    ],
)
def test_simulate_bad_plan(tmp_path, text, where):
    (tmp_path / "bad.csv").write_text(text)
    done = run_cli(["simulate", "--poses-from", "bad.csv", "--out", "m.csv"], tmp_path)
    assert done.returncode == 2, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert "bad.csv" in done.stderr and where in done.stderr, done.stderr
    assert not (tmp_path / "m.csv").exists()


def test_simulate_poses_and_plan_exclusive(planned, tmp_path):
    folder, _ = planned
    args = ["simulate", "--poses", "5", "--poses-from", str(folder / "plan.csv"), "--out", "m.csv"]
    done = run_cli(args, tmp_path)
    assert done.returncode == 2 and "--poses-from" in done.stderr
    assert not (tmp_path / "m.csv").exists()
