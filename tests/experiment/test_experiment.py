"""The paper's experiment: Table 1, ISO 9283, the files of a run, sweeps and resumption."""

import dataclasses
import json

import numpy as np
import pytest

from study.experiment import expand_grid, grid_label, load_config, run_study, run_sweep
from study.simulation import RP_PER_SIGMA, iso9283, trimmed_mean
from study.viz import study_figures, sweep_plot


def small_config(**experiment):
    config = load_config()
    return dataclasses.replace(
        config,
        device=dataclasses.replace(config.device, poses=30),
        ga=dataclasses.replace(config.ga, generations=40, population=60),
        calibration=dataclasses.replace(config.calibration, compare_models=[]),
        experiment=dataclasses.replace(config.experiment, workspace_poses=50, **experiment),
        camera=None,
    )


def test_trimmed_mean_drops_largest_and_smallest():
    assert trimmed_mean([5.0, 1.0, 2.0, 3.0, 100.0]) == pytest.approx(10 / 3)
    assert trimmed_mean([1.0, 2.0]) == 1.5


def test_iso9283_accuracy_and_repeatability():
    commanded = np.zeros(3)
    attained = (
        np.array([[1.0, 0, 0], [1.0, 0.1, 0], [1.0, -0.1, 0], [1.0, 0, 0.1], [1.0, 0, -0.1]]) * 1e-3
    )
    iso = iso9283(attained, commanded)
    assert iso["AP_mm"] == pytest.approx(1.0)
    l = np.array([0.0, 0.1, 0.1, 0.1, 0.1])
    assert iso["RP_mm"] == pytest.approx(l.mean() + 3 * l.std(ddof=1))


def test_rp_per_sigma_matches_sampling():
    rng = np.random.default_rng(0)
    l = np.linalg.norm(rng.normal(size=(200000, 3)), axis=1)
    assert l.mean() + 3 * l.std() == pytest.approx(RP_PER_SIGMA, rel=0.01)


def test_study_run_writes_every_file_and_reproduces_table1(tmp_path):
    report = run_study(
        small_config(scene=False),
        tmp_path / "run",
        force=False,
        progress=False,
        figures=study_figures,
    )
    folder = tmp_path / "run"
    for name in (
        "report.json",
        "report.md",
        "table1.csv",
        "config.json",
        "timing.json",
        "convergence.png",
        "trials.png",
        "workspace.png",
        "offsets.png",
        "calibration/calibrated.urdf",
        "calibration/parameters.json",
    ):
        assert (folder / name).is_file(), name
    assert len(report["table1"]) == 10
    assert {r["point"] for r in report["table1"]} == {"A", "B"}
    s = report["summary"]
    assert s["calibrated"]["mean_mm"] < 0.1 and s["calibrated"]["max_mm"] < 0.2
    assert s["conventional"]["mean_mm"] > 0.5
    assert set(report["iso9283"]) == {"A", "B"}
    assert report["first_order_check"]["remainder_ratio"] > 3
    table = (folder / "table1.csv").read_text().splitlines()
    assert table[0].startswith("trial,point") and len(table) == 11
    assert "| calibrated |" in (folder / "report.md").read_text()
    assert json.loads((folder / "config.json").read_text())["name"] == "paper"


def test_sweep_expands_runs_in_parallel_and_resumes(tmp_path):
    base = small_config(scene=False)
    base = dataclasses.replace(base, device=dataclasses.replace(base.device, noise_mm=[0.01, 0.05]))
    grid = expand_grid(base)
    assert [grid_label(c, base) for c in grid] == ["noise_mm=0.01", "noise_mm=0.05"]
    out = tmp_path / "sweep"
    run_sweep(base, grid, out, force=False, workers=2, progress=False, sweep_figure=sweep_plot)
    summary = (out / "summary.csv").read_text().splitlines()
    assert summary[0].startswith("noise_mm,label") and len(summary) == 3
    assert (out / "sweep.png").is_file()
    # a restarted sweep carries on: finished runs are not run again
    stamp = (out / "runs" / "noise_mm=0.01" / "report.json").stat().st_mtime_ns
    (out / "runs" / "noise_mm=0.05").rename(out / "runs" / "gone")
    run_sweep(base, grid, out, force=False, workers=1, progress=False)
    assert (out / "runs" / "noise_mm=0.01" / "report.json").stat().st_mtime_ns == stamp
    assert (out / "runs" / "noise_mm=0.05" / "report.json").is_file()
    assert (out / "summary.csv").read_text().splitlines() == summary


def test_results_do_not_depend_on_the_number_of_workers(tmp_path):
    base = small_config(scene=False)
    base = dataclasses.replace(base, seed=[3, 4])
    grid = expand_grid(base)
    for workers in (1, 2):
        run_sweep(
            base, grid, tmp_path / f"w{workers}", force=False, workers=workers, progress=False
        )
    for point in ("seed=3", "seed=4"):
        one = (tmp_path / "w1" / "runs" / point / "report.json").read_bytes()
        two = (tmp_path / "w2" / "runs" / point / "report.json").read_bytes()
        assert one == two
    assert (tmp_path / "w1" / "summary.csv").read_bytes() == (
        tmp_path / "w2" / "summary.csv"
    ).read_bytes()
