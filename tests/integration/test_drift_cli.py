"""``calibrate --drift temperature`` through ``predict`` and ``compensate`` on a simulated UR5
whose lengths expand by a known α (1/K) with the file's temperature_c column."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import run_cli

from study import load_robot
from study.export import load_calibration
from study.models import DriftModel, Parameterization

ALPHA = 2.3e-5  # aluminium, 1/K
NOISE_M = 2e-5


def _write(path: Path, n: int, seed: int, column: bool = True) -> None:
    robot = load_robot("ur5")
    truth = DriftModel(Parameterization(robot, "dh"), "temperature_c", 25.0)
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(n, rng)
    t = rng.uniform(15, 35, n)
    x = np.r_[np.zeros(truth.base.n), ALPHA]
    p = truth.positions(truth.with_column(q, t), x) + rng.normal(0, NOISE_M, (n, 3))
    head = [f"q{j}" for j in range(1, 7)] + ["x", "y", "z"] + ["temperature_c"] * column
    body = [np.r_[a, b, [c] if column else []] for a, b, c in zip(q, p, t, strict=True)]
    lines = [",".join(head)] + [",".join(f"{v:.12g}" for v in row) for row in body]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("drift")
    _write(folder / "train.csv", 80, 1)
    _write(folder / "fresh.csv", 60, 2)
    _write(folder / "plain.csv", 60, 2, column=False)
    args = ["calibrate", "--measurements", "train.csv", "--out", "cal", "--method", "lm"]
    run_cli([*args, "--drift", "temperature", "--seed", "1", "--quiet"], folder, check=True)
    return folder


def test_calibrate_reports_the_expansion(folder):
    report = json.loads((folder / "cal" / "report.json").read_text(encoding="utf-8"))
    (alpha,) = report["drift"]["parameters"]
    assert alpha["name"] == "drift_expansion_per_k" and alpha["unit"] == "1/K"
    assert abs(alpha["value"] - ALPHA) < 4 * alpha["std"]  # the fit's std: tests/models


def test_predict_needs_the_temperature(folder):
    done = run_cli(
        ["predict", "--calibration", "cal", "--measurements", "plain.csv", "--out", "p.csv"], folder
    )
    assert done.returncode == 2 and "\n" not in done.stderr.strip()
    assert "plain.csv: the model drifts with temperature_c" in done.stderr
    assert not (folder / "p.csv").exists()
    at = ["predict", "--calibration", "cal", "--measurements", "plain.csv", "--out", "p.csv"]
    run_cli([*at, "--temperature-c", "25"], folder, check=True)
    run_cli(
        ["predict", "--calibration", "cal", "--measurements", "fresh.csv", "--out", "f.csv"],
        folder,
        check=True,
    )
    # the column's temperatures put the points where they are; one temperature for all misses
    with_column = np.genfromtxt(folder / "f.csv", delimiter=",", names=True)["error_mm"]
    at_25 = np.genfromtxt(folder / "p.csv", delimiter=",", names=True)["error_mm"]
    floor_mm = np.sqrt(3) * NOISE_M * 1e3  # the RMS |e| of the noise alone
    assert np.sqrt(np.mean(with_column**2)) < 1.5 * floor_mm
    assert np.sqrt(np.mean(at_25**2)) > 2 * floor_mm  # α·ΔT·L: 2.3e-5 · ±10 K · ~0.5 m


def test_compensate_at_a_temperature(folder):
    base = ["compensate", "--calibration", "cal", "--target", "0.4,0.1,0.3"]
    done = run_cli(base, folder)
    assert done.returncode == 2 and "expected --temperature-c VALUE" in done.stderr
    done = run_cli([*base, "--temperature-c", "35"], folder, check=True)
    out = json.loads(done.stdout)
    assert out["temperature_c"] == 35.0 and out["new_measurement_sigma_mm"] > 0
    _, model, x = load_calibration(folder / "cal")
    q = np.array(out["q_calibrated_rad"])
    reached = model.positions(model.with_column(q[None], 35.0), x)[0]
    assert np.linalg.norm(reached - [0.4, 0.1, 0.3]) < 1e-6  # the IK's tolerance
    cold = model.positions(model.with_column(q[None], model.reference), x)[0]
    assert np.linalg.norm(cold - [0.4, 0.1, 0.3]) > 1e-5  # the drift did move the aim
