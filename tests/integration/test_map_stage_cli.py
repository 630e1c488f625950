"""``--model auto``'s stage 3 over every stage's choice, through ``calibrate`` and ``predict``.

The WAM grid (216 real rows, every one a training row here: nothing is held out or
judged): stage 2 adds harmonics to the complete model, and the map over the complete
model alone has the lower CV RMS (study.cli._mapstage).
"""

from __future__ import annotations

import csv
import json

import numpy as np

from study.calibration._auto import choose_map_stage
from tests.helpers import data_file, run_cli

WAM = "jacobi_wam_lasertracker_grid.csv"


def test_auto_weighs_the_map_over_the_first_stage_on_the_wam_grid(tmp_path):
    grid = data_file(WAM)
    args = ["calibrate", "--robot", "wam", "--measurements", str(grid), "--mapping", "jacobi_wam"]
    args += ["--measurement-frame", "unknown", "--tool-point", "unknown", "--model", "auto"]
    done = run_cli([*args, "--seed", "1", "--out", "wam", "--quiet"], tmp_path, check=True)
    report = json.loads((tmp_path / "wam" / "report.json").read_text())
    stages = report["model_choice"]["stages"]
    section = report["residual_map_choice"]
    names = [line["name"] for line in section["lines"]]
    # the stage-2 choice, it with its map, and the stage-1 choice with its map
    assert names == [stages[1], stages[1] + "+map", stages[0] + "+map"], names
    for line in section["lines"]:
        assert line["cv_rms_se_mm"] > 0 and line["parameters"] > 0
    winner = choose_map_stage(section["lines"])["name"]
    assert section["chosen"] == winner
    assert winner == stages[0] + "+map", section  # what the grid's training CV shows
    assert stages == [stages[0], stages[1], winner]
    assert report["model_choice"]["chosen"] == stages[0]
    assert "harmonics" not in stages[0] and "harmonics" in stages[1]
    # the choice's own fit is the stage-1 choice's, not the stage-2 one's it replaced
    row = next(row for row in report["model_choice"]["table"] if row["name"] == stages[0])
    assert report["model_choice"]["n_fitted"] == row["n_fitted"], report["model_choice"]
    fitted = json.loads((tmp_path / "wam" / "parameters.json").read_text())["parameters"]
    assert set(report["model_choice"]["parameters"]) == {p["name"] for p in fitted}
    assert f"({stages[0]}, " in done.stdout.splitlines()[0], done.stdout
    assert f"  map stage, CV RMS mm: {stages[1]} " in done.stdout, done.stdout
    assert f"; chose {winner}\n" in done.stdout, done.stdout
    assert section["keep"] and (tmp_path / "wam" / "residual_map.npz").is_file()
    page = (tmp_path / "wam" / "report.md").read_text()
    assert f"- model: {stages[0]} (" in page and f"; chose {winner}" in page, page
    # the S1 line's figures are the kept map's CV: the folder is the line's
    cv = report["new_measurement"]["cross_validation"]
    assert abs(cv["with_map_rms_mm"] - section["lines"][2]["cv_rms_mm"]) < 1e-9
    predicted = run_cli(
        ["predict", "--calibration", "wam", "--measurements", str(grid), "--mapping", "jacobi_wam"]
        + ["--out", "p.csv"],
        tmp_path,
        check=True,
    )
    assert "sigma_new" in predicted.stdout
    with (tmp_path / "p.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    error = np.array([float(row["error_mm"]) for row in rows])
    # in-sample with the map, below the model alone's training RMS
    assert np.sqrt(np.mean(error**2)) < report["residuals"]["train"]["after"]["rms_mm"]
