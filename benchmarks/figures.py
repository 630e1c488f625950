"""Rerun the figures the README prints and write them to ``docs/figures.json``.

    python benchmarks/figures.py            # the quick ones (a few minutes): Table 1, UR10e, TIAGo
    python benchmarks/figures.py --real     # also the real laser-tracker sets (bench_real.py, longer)
    python benchmarks/figures.py --check    # rerun, and exit 1 if a number differs from the file

Each figure is a key, the value, the command that makes it (run in a fresh temporary folder,
``study`` meaning ``python -m study``) and its seed. ``tests/test_figures.py`` checks that
every number of the README's results table equals its entry here, to the digits shown, so a
figure cannot go stale without a test failing; rerunning this script after a change that
moves a number is how the README is brought up to date.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FIGURES_FILE = ROOT / "docs" / "figures.json"
DATA = "$STUDY_SHARED_DATA"


@dataclass(frozen=True)
class Figure:
    """One run and the figures read from its outputs."""

    name: str
    commands: tuple[str, ...]  # shell lines, run in order in one temporary folder
    read: Callable[[Path], dict[str, float]]
    seed: int
    real: bool = False  # a bench_real.py run: only with --real


def _table1(folder: Path) -> dict[str, float]:
    with (folder / "runs" / "paper" / "table1.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    calibrated = np.array([float(r["calibrated_mm"]) for r in rows])
    conventional = np.array([float(r["conventional_mm"]) for r in rows])
    return {
        "calibrated_mean_mm": float(calibrated.mean()),
        "calibrated_max_mm": float(calibrated.max()),
        "conventional_mean_mm": float(conventional.mean()),
        "conventional_max_mm": float(conventional.max()),
    }


def _table1_random(folder: Path) -> dict[str, float]:
    with (folder / "runs" / "random" / "table1.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    calibrated = np.array([float(r["calibrated_mm"]) for r in rows])
    return {
        "calibrated_mean_mm": float(calibrated.mean()),
        "calibrated_max_mm": float(calibrated.max()),
    }


def _payload_sweep(folder: Path) -> dict[str, float]:
    with (folder / "runs" / "paper_payload" / "summary.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    out = {}
    for row in rows:
        kind = "compliant" if row["compliance"] == "True" else "rigid"
        for key in ("calibrated_mean_mm", "calibrated_max_mm", "workspace_after_rms_mm"):
            out[f"{kind}_{key}"] = float(row[key])
        out["conventional_mean_mm"] = float(row["conventional_mean_mm"])
        out["conventional_max_mm"] = float(row["conventional_max_mm"])
    return out


def _holdout_rms(folder: Path) -> dict[str, float]:
    report = json.loads((folder / "cal" / "report.json").read_text())
    return {"holdout_rms_mm": float(report["residuals"]["holdout"]["after"]["rms_mm"])}


def _predicted_rms(folder: Path) -> dict[str, float]:
    with (folder / "p.csv").open() as handle:
        errors = np.array([float(r["error_mm"]) for r in csv.DictReader(handle)])
    return {"rms_mm": float(np.sqrt(np.mean(errors**2))), "mean_mm": float(errors.mean())}


def _real(name: str) -> Callable[[Path], dict[str, float]]:
    def read(folder: Path) -> dict[str, float]:
        path = folder if folder.suffix == ".json" else folder / "real.json"
        rows = json.loads(path.read_text()).get(name, [])
        out = {}
        for row in rows:
            key = row["model"].split()[0].rstrip(",").replace("+", "_")
            if "re-registered" in row["model"]:
                key += "_reregistered"
            out[f"{key}_mean_mm"] = row["mean_mm"]
            out[f"{key}_rms_mm"] = row["rms_mm"]
        return out

    return read


FIGURES = (
    Figure("table1", ("study run --quiet --out runs/paper",), _table1, 1),
    Figure(
        "table1_random",
        (
            "sed '/^\\[plan\\]/,/^\\[/ s/^enabled = true/enabled = false/' $CONFIGS/paper.toml > random.toml",
            "grep -q '^enabled = false' random.toml",
            "study run random.toml --quiet --out runs/random",
        ),
        _table1_random,
        1,
    ),
    Figure(
        "paper_payload",
        ("study run $CONFIGS/paper_payload.toml --quiet --out runs/paper_payload",),
        _payload_sweep,
        1,
    ),
    Figure(
        "ur10e",
        (
            f"study calibrate --robot ur10e --measurements {DATA}/figaroh_ur10e_calibration.csv "
            "--mapping figaroh_ur10e --measurement-frame unknown --tool-point unknown "
            "--model auto --holdout 0.3043 --seed 2 --quiet --out cal",
        ),
        _holdout_rms,
        2,
    ),
    Figure(
        "tiago",
        (
            f"study calibrate --robot tiago --measurements {DATA}/figaroh_tiago_mocap_training_2021-11-30.csv "
            "--mapping figaroh_tiago --measurement-frame unknown --tool-point unknown --model auto "
            "--seed 1 --quiet --out cal",
            f"study predict --calibration cal --measurements {DATA}/figaroh_tiago_mocap_validation_2021-11-26.csv "
            "--mapping figaroh_tiago --out p.csv",
        ),
        _predicted_rms,
        1,
    ),
    *(
        Figure(
            f"real_{name}",
            (f"python benchmarks/bench_real.py --sets {name} --json real.json",),
            _real(name),
            1,
            real=True,
        )
        for name in ("ur5", "wam", "ur10")
    ),
)


def run_figure(figure: Figure) -> dict[str, float]:
    """Run one figure's commands in a fresh temporary folder and read its numbers."""
    env = dict(os.environ, CONFIGS=str(ROOT / "configs"))
    with tempfile.TemporaryDirectory(prefix=f"figure_{figure.name}_") as tmp:
        for line in figure.commands:
            shell = (
                line.replace("study ", f"{sys.executable} -m study ", 1)
                if line.startswith("study ")
                else line.replace("python benchmarks/", f"{sys.executable} {ROOT}/benchmarks/", 1)
            )
            done = subprocess.run(
                shell, shell=True, cwd=tmp, env=env, capture_output=True, text=True
            )
            if done.returncode != 0:
                raise SystemExit(f"figures: {figure.name}: {line}: {done.stderr.strip()[-2000:]}")
        return figure.read(Path(tmp))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--real", action="store_true", help="also rerun bench_real.py's sets")
    parser.add_argument(
        "--real-json",
        type=Path,
        help="read the real sets' rows from this bench_real.py --json file instead of rerunning "
        "(rows merge into the entries already there)",
    )
    parser.add_argument("--only", nargs="*", help="only these figure names")
    parser.add_argument("--check", action="store_true", help="exit 1 if a number differs")
    args = parser.parse_args()
    if not os.environ.get("STUDY_SHARED_DATA"):
        os.environ["STUDY_SHARED_DATA"] = str(ROOT.parent / "shared" / "data")
    old = json.loads(FIGURES_FILE.read_text()) if FIGURES_FILE.is_file() else {}
    new = dict(old)
    for figure in FIGURES:
        real = args.real or args.real_json is not None
        if (figure.real and not real) or (args.only and figure.name not in args.only):
            continue
        if figure.real and args.real_json is not None:
            values = {**old.get(figure.name, {}).get("values", {}), **figure.read(args.real_json)}
            if not values:
                continue
        else:
            values = run_figure(figure)
        new[figure.name] = {
            "commands": list(figure.commands),
            "seed": figure.seed,
            "values": {k: round(v, 6) for k, v in values.items()},
        }
        print(figure.name, json.dumps(new[figure.name]["values"]), flush=True)
    if args.check:
        differs = [k for k in new if old.get(k, {}).get("values") != new[k]["values"]]
        if differs:
            raise SystemExit(f"figures: changed: {', '.join(differs)}")
        return
    FIGURES_FILE.write_text(json.dumps(new, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"wrote {FIGURES_FILE}")


if __name__ == "__main__":
    main()
