"""sigma_new_mm and the residual map through the command line, on a simulated UR5 cell.

The truth is geometric (a factory-like UR5), the device's noise 0.05 mm per axis: a
``complete`` fit leaves only noise, so the leftover σ per axis is the noise and a fresh
*measured* point's |e|²/σ_new² averages 1 within a χ² bound for the rows involved.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from helpers import run_cli

NOISE_MM = 0.05
TRAIN, FRESH = 120, 300
#: 4 standard errors of mean(|e|²/σ²): the fresh rows' χ²₃/3 spread plus τ²'s own
#: estimation error from the training rows.
RATIO_BOUND = 4 * math.sqrt(2 / (3 * FRESH) + 2 / (3 * TRAIN))


@pytest.fixture(scope="module")
def cell(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("cell")
    sim = ["simulate", "--robot", "ur5", "--truth", "factory-like:seed=3"]
    sim += ["--noise-mm", str(NOISE_MM)]
    run_cli([*sim, "--poses", str(TRAIN), "--seed", "1", "--out", "train.csv"], folder, True)
    run_cli([*sim, "--poses", str(FRESH), "--seed", "2", "--out", "fresh.csv"], folder, True)
    base = ["calibrate", "--measurements", "train.csv", "--model", "complete"]
    base += ["--method", "lm", "--quiet", "--cv", "0"]
    run_cli([*base, "--out", "cal"], folder, True)
    run_cli([*base, "--residual-map", "--out", "calmap"], folder, True)
    return folder


def _ratio(folder: Path, calibration: str) -> tuple[float, dict]:
    out = f"pred_{calibration}.csv"
    run_cli(
        ["predict", "--calibration", calibration, "--measurements", "fresh.csv", "--out", out],
        folder,
        True,
    )
    rows = list(csv.DictReader((folder / out).open(encoding="utf-8")))
    error = np.array([float(r["error_mm"]) for r in rows])
    sigma = np.array([float(r["sigma_new_mm"]) for r in rows])
    return float(np.mean((error / sigma) ** 2)), json.loads(
        (folder / calibration / "report.json").read_text()
    )


def test_sigma_new_holds_on_fresh_measured_rows(cell: Path):
    ratio, report = _ratio(cell, "cal")
    assert abs(ratio - 1) < RATIO_BOUND, ratio
    tau = np.array(report["new_measurement"]["leftover_sigma_mm_per_axis"])
    # τ per axis is the noise: relative spread of a σ from n rows is 1/√(2n)
    assert np.all(np.abs(tau / NOISE_MM - 1) < 4 / math.sqrt(2 * TRAIN)), tau
    # sigma_mm (the model's part alone) is far too small for a measured point
    rows = list(csv.DictReader((cell / "pred_cal.csv").open(encoding="utf-8")))
    e = np.array([float(r["error_mm"]) for r in rows])
    s = np.array([float(r["sigma_mm"]) for r in rows])
    assert np.mean((e / s) ** 2) > 3


def test_residual_map_on_geometric_data_keeps_sigma_new(cell: Path):
    ratio, report = _ratio(cell, "calmap")
    assert abs(ratio - 1) < RATIO_BOUND, ratio
    mapped = report["residual_map"]
    assert mapped["rows"] == TRAIN
    # no structure to find: the map gains nothing beyond the noise's spread in CV
    assert mapped["cv_gain_mm"] < 4 * NOISE_MM / math.sqrt(TRAIN)


def test_compensate_through_the_map(cell: Path):
    done = {}
    for calibration in ("cal", "calmap"):
        args = ["compensate", "--calibration", calibration, "--target", "0.4,0.1,0.3"]
        done[calibration] = json.loads(run_cli(args, cell, True).stdout)
    assert done["cal"]["residual_map"] is False and done["calmap"]["residual_map"] is True
    for answer in done.values():
        assert answer["new_measurement_sigma_mm"] > answer["predicted_sigma_mm"]


#: The line each damage gives (docs/errors.md's rows), after the file's path.
DAMAGED = {
    "garbage": "not a readable residual map (ValueError: This file contains pickled (object) data.",
    "truncated": "not a readable residual map (BadZipFile",
    "tampered": "the arrays do not fit together (inputs (120, 12), alpha (119, 3)",
    "leftover": "malformed (KeyError: 'leftover_variance_m2_per_axis')",
    "no-frame": "no 'frame' array: a residual map in its station's device frame, written "
    "before maps were kept in the robot's base frame; calibrate again with --residual-map",
    "other-frame": "array 'frame' is 'device'; expected the 0-D string 'base' (the robot's "
    "base frame)",
    "deleted": "missing, while new_measurement.json beside it was fitted with a residual map "
    "(the calibration kept one); expected the file 'study calibrate' wrote: put it back, or "
    "calibrate again",
}


@pytest.mark.parametrize("damage", list(DAMAGED))
def test_a_damaged_map_is_one_line(cell: Path, tmp_path: Path, damage: str):
    folder = tmp_path / "cal"
    folder.mkdir()
    for path in (cell / "calmap").iterdir():
        if path.is_file():
            (folder / path.name).write_bytes(path.read_bytes())
    npz = folder / "residual_map.npz"
    named = "new_measurement.json" if damage == "leftover" else npz.name
    if damage == "leftover":
        (folder / named).write_text('{"a": 1}', encoding="utf-8")
    elif damage == "garbage":
        npz.write_bytes(b"not a zip at all")
    elif damage == "truncated":
        npz.write_bytes(npz.read_bytes()[: len(npz.read_bytes()) // 2])
    elif damage == "deleted":  # without it, σ_new would lose the map's variance, silently
        npz.unlink()
    else:  # an array swapped for one of the wrong shape, the frame's dropped or changed
        arrays = dict(np.load(npz, allow_pickle=False))
        if damage == "tampered":
            arrays["alpha"] = arrays["alpha"][:-1]
        elif damage == "no-frame":
            del arrays["frame"]
        else:
            arrays["frame"] = np.array("device")
        np.savez(npz, **arrays)
    args = ["predict", "--calibration", str(folder), "--measurements", str(cell / "fresh.csv")]
    done = run_cli([*args, "--out", str(tmp_path / "p.csv")], tmp_path)
    assert done.returncode == 2, done.stderr
    assert named in done.stderr and done.stderr.count("\n") == 1, done.stderr
    assert f"{named}: {DAMAGED[damage]}" in done.stderr, done.stderr
    assert not (tmp_path / "p.csv").exists()


@pytest.mark.parametrize("command", ["compensate", "register"])
def test_a_deleted_map_is_refused_by_every_command(cell: Path, tmp_path: Path, command: str):
    """compensate and register refuse a folder whose map is gone, as predict does."""
    folder = tmp_path / "cal"
    folder.mkdir()
    for path in (cell / "calmap").iterdir():
        if path.is_file() and path.name != "residual_map.npz":
            (folder / path.name).write_bytes(path.read_bytes())
    if command == "compensate":
        args = ["compensate", "--calibration", str(folder), "--target", "0.4,0.1,0.3"]
    else:
        args = ["register", "--calibration", str(folder), "--measurements"]
        args += [str(cell / "fresh.csv"), "--out", str(tmp_path / "new")]
    done = run_cli(args, tmp_path)
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert f"residual_map.npz: {DAMAGED['deleted']}" in done.stderr, done.stderr
    assert not (tmp_path / "new").exists()


def test_a_folder_without_a_map_needs_none(cell: Path):
    """A calibration that kept no map says so: predict runs without residual_map.npz."""
    saved = json.loads((cell / "cal" / "new_measurement.json").read_text(encoding="utf-8"))
    assert saved["residual_map"] is False
    mapped = json.loads((cell / "calmap" / "new_measurement.json").read_text(encoding="utf-8"))
    assert mapped["residual_map"] is True


def test_auto_on_geometric_data_adds_no_term_and_keeps_no_map(cell: Path):
    """``--model auto`` (the one rule, staged, by default) on a geometric truth: no term, no map."""
    args = ["calibrate", "--measurements", "train.csv", "--model", "auto", "--method", "lm"]
    args += ["--cv-repeats", "1"]
    run_cli([*args, "--quiet", "--cv", "0", "--out", "calauto"], cell, True)
    report = json.loads((cell / "calauto" / "report.json").read_text())
    choice = report["model_choice"]
    names = {row["name"] for row in choice["table"]}
    assert {"complete+compliance", "complete+harmonics2"} <= names or {
        "dh+compliance",
        "dh+harmonics2",
    } <= names
    assert not any(term in choice["chosen"] for term in ("compliance", "harmonics"))
    stage = report["residual_map_choice"]
    assert stage["rule"] == choice["rule"] == "one_se_step" and stage["keep"] is False
    assert not (cell / "calauto" / "residual_map.npz").exists()
    # the readable report names the model chosen, not only its family, and the map's verdict
    page = (cell / "calauto" / "report.md").read_text(encoding="utf-8")
    assert f"- model chosen by `--model auto` (one_se_step): {choice['chosen']}" in page
    assert "- residual map: not kept" in page


def test_auto_keeps_no_map_on_a_small_geometric_cell(tmp_path: Path):
    """80 poses of a factory-like (geometric) UR5: the map's folds fit their own hyperparameters.

    Fixed from the map on every training row, the held-out rows took part in choosing them
    and the map looked better than none (CV RMS 0.0390 -> 0.0373 mm, kept); with each
    fold's own it is worse (0.0410), as it is on fresh rows.
    """
    truth = ["--robot", "ur5", "--truth", "factory-like:seed=3", "--noise-mm", "0.02"]
    run_cli(["simulate", *truth, "--poses", "80", "--seed", "2", "--out", "s.csv"], tmp_path, True)
    args = ["calibrate", "--robot", "ur5", "--measurements", "s.csv", "--model", "auto"]
    run_cli([*args, "--method", "lm", "--seed", "1", "--quiet", "--out", "cal"], tmp_path, True)
    report = json.loads((tmp_path / "cal" / "report.json").read_text())
    stage = report["residual_map_choice"]
    assert stage["keep"] is False and stage["cv_rms_mm_with"] > stage["cv_rms_mm_without"]
    assert not (tmp_path / "cal" / "residual_map.npz").exists()


def test_held_out_rows_are_judged_with_the_map_too(cell: Path):
    """With --holdout, report.json gives the held-out residual with the map, as predict does.

    The report's ``residuals.holdout`` is the model's alone; a user compares the printed
    held-out figure with ``study predict``'s on those rows, which adds the map.
    """
    from study.calibration import split_rows

    args = ["calibrate", "--measurements", "train.csv", "--model", "complete", "--method", "lm"]
    args += ["--quiet", "--cv", "0", "--residual-map", "--holdout", "0.25", "--seed", "3"]
    done = run_cli([*args, "--out", "calhold"], cell, True)
    report = json.loads((cell / "calhold" / "report.json").read_text())
    held = report["residual_map"]["holdout_with_map"]
    assert held["rows"] == report["measurements"]["holdout_rows"] == TRAIN // 4
    assert (
        f"held-out RMS with the residual map (as study predict gives it): {held['rms_mm']:.4f}"
        in done.stdout
    )
    out = "pred_calhold.csv"
    predict = ["predict", "--calibration", "calhold", "--measurements", "train.csv"]
    run_cli([*predict, "--out", out], cell, True)
    rows = list(csv.DictReader((cell / out).open(encoding="utf-8")))
    holdout = split_rows(TRAIN, 0.25, 3)[1]
    error = np.array([float(rows[i]["error_mm"]) for i in holdout])
    assert math.isclose(held["rms_mm"], float(np.sqrt(np.mean(error**2))), rel_tol=1e-9)
    assert math.isclose(held["max_mm"], float(error.max()), rel_tol=1e-9)
    page = (cell / "calhold" / "report.md").read_text(encoding="utf-8")
    assert f"; held-out RMS with it {held['rms_mm']:.4f} mm ({held['rows']} rows;" in page
    tau = report["new_measurement"]["leftover_sigma_mm_per_axis"]
    assert f"- a new measurement's leftover σ per axis ({tau[0]:.4f}, " in page
