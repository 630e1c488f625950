"""``study plan --after FOLDER``: poses chosen to add to a calibration's training postures."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import run_cli, ur5_target_sigma_mm

from study.planning import PAPER_TARGETS_M, read_plan

GIVEN = 30
NOISE_M = 2e-5  # the planner's default noise per axis


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    folder = tmp_path_factory.mktemp("after")
    for args in (
        ["simulate", "--robot", "ur5", "--poses", str(GIVEN), "--seed", "1", "--out", "m.csv"],
        ["calibrate", "--robot", "ur5", "--measurements", "m.csv", "--model", "complete"]
        + ["--out", "cal", "--quiet"],
        ["plan", "--robot", "ur5", "--after", "cal", "--poses", "6", "--candidates", "300"]
        + ["--out", "p.csv"],
    ):
        done = run_cli(args, folder, check=True)
    return folder, done


def union_sigma_mm(q: np.ndarray) -> np.ndarray:
    """The predicted σ at A and B (mm) of poses q, by a QR solve (tests/helpers.py)."""
    return ur5_target_sigma_mm(q, NOISE_M)[0]


def test_plan_after_a_calibration(planned):
    """plan.json records the 30 given postures; the union beats them alone, and beats 6 more
    poses as good as theirs (σ falls by sqrt(30/36) then)."""
    folder, done = planned
    summary = json.loads((folder / "p.json").read_text())
    after = summary["after"]
    assert after["poses"] == GIVEN and after["from"] == "cal"
    assert summary["poses"] == 6 and len(read_plan(folder / "p.csv")) == 6
    union = summary["methods"]["ga"]["targets_mm"]
    assert union < after["targets_mm"] * np.sqrt(GIVEN / (GIVEN + 6))
    assert "to add to the 30 postures of cal" in done.stdout
    assert "given alone: targets_mm" in done.stdout


def test_written_figures_are_of_the_union(planned):
    """The given alone and the GA's union, recomputed from the two files."""
    folder, _ = planned
    summary = json.loads((folder / "p.json").read_text())
    given = read_plan(folder / "cal" / "training_postures.csv")
    new = read_plan(folder / "p.csv")
    for q, written in (
        (given, summary["after"]["sigma_mm"]),
        (np.vstack([given, new]), summary["methods"]["ga"]["sigma_mm"]),
    ):
        assert np.allclose(union_sigma_mm(q), [written[k] for k in PAPER_TARGETS_M], rtol=1e-6)
