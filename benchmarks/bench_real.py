"""One table over every real set in ``shared/data``: the package as a user runs it.

    python benchmarks/bench_real.py                 # every set (several minutes)
    python benchmarks/bench_real.py --sets ur5 wam  # some of them
    python benchmarks/bench_real.py --json out.json # also write the figures

Each row is made the way a user would: ``study calibrate`` on the training rows of the file
as it comes (its shipped mapping), ``study predict`` on the judged rows, and (for the UR10,
the default row and every row with a residual map, which ``study register`` carries)
``study register`` then ``study predict`` for a re-registered station. The folds and splits
are line subsets of the original file written to a temporary folder (header + the chosen
lines, verbatim), so the mapping reads them exactly as it reads the whole file; nothing is
copied into the repository.

PROTOCOL (declared before the script first ran; kept since, see the git history):

| set | file | rows | which rows fit, which judge | seed | figure | published |
|---|---|---|---|---|---|---|
| ur5 | jacobi_ur5_lasertracker_grid.csv | 1000 | 5-fold CV: ``fold_indices(1000, 5, seed=1)``; each fold judged by the model fitted on the other four | 1 | mean |e| mm over the 1000 judged rows; RMS; E[|e|^2/sigma_new^2] | 0.155 mm mean, hybrid MDH+GNN on 20 random test poses not here (uncalibrated 2.566) |
| wam | jacobi_wam_lasertracker_grid.csv | 216 | 5-fold CV, ``fold_indices(216, 5, seed=1)`` | 1 | as ur5 | 2.92 mm mean, same hybrid (uncalibrated 17.77) |
| ur10 | landgraf_ur10_leica_series_c_random_poses.csv | 2773 | fit on ``split_rows(2773, 0.5, seed=1)[0]``, judge ``[1]``; re-registered: ``study register`` on every 10th judged row (file order), judge the other judged rows | 1 | RMS |e| mm on the judged rows (mean beside it) | none found (Landgraf et al., CASE 2021) |
| tiago | figaroh_tiago_mocap_training_2021-11-30.csv -> ..._validation_2021-11-26.csv | 37 -> 62 | FIGAROH's frozen protocol: fit training, judge validation | 1 | RMS |e| mm (norm RMSE) | 3.07 mm, FIGAROH ``full_params`` |
| ur10e | figaroh_ur10e_calibration.csv | 23 | ``split_rows(23, 7/23, seed=2)``: 16 fit, 7 judge | 2 | RMS |e| mm | 4.1 mm, FIGAROH |

Every fit: ``--measurement-frame unknown --tool-point unknown --seed <seed>``; the default is
``--model auto``; the other rows name their ``--model`` and flags. "best" is the row with the
lowest *training-rows* cross-validated figure (the report's CV), never the judged figure.
``reserved/`` is never read.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from study.calibration import fold_indices, split_rows
from study.resources import data_dir

#: Published figures, mm, and what they are.
PUBLISHED = {
    "ur5": (0.155, "mean, thesis hybrid MDH+GNN, 20 random test poses (not here)"),
    "wam": (2.92, "mean, thesis hybrid MDH+GNN"),
    "ur10": (None, "none found"),
    "tiago": (3.07, "RMS, FIGAROH full_params"),
    "ur10e": (4.1, "RMS, FIGAROH"),
}
UNKNOWN = ("--measurement-frame", "unknown", "--tool-point", "unknown")


@dataclass(frozen=True)
class RealSet:
    """One real set: its file(s), robot, mapping, protocol and the models tried."""

    name: str
    robot: str
    mapping: str
    train_file: str
    judge_file: str | None  # None: rows of train_file judge (folds or a split)
    protocol: str  # "kfold", "split" or "files"
    seed: int
    fraction: float = 0.0
    models: tuple[tuple[str, tuple[str, ...]], ...] = field(default_factory=tuple)
    figure: str = "mean"  # "mean" or "rms": the headline figure
    register_every: int = 0  # > 0: also re-register on every n-th judged row


#: The rows of the model terms beyond the geometry (issue: a row per term).
TERMS = (
    ("complete+harmonics2", ("--model", "complete", "--harmonics", "2", "--method", "lm")),
    ("complete+harmonics4", ("--model", "complete", "--harmonics", "4", "--method", "lm")),
    ("complete+map", ("--model", "complete", "--residual-map", "--method", "lm")),
)
#: ... and the drift row of a set whose file carries a varying temperature column.
DRIFT_TERM = (
    "complete+drift_temperature",
    ("--model", "complete", "--drift", "temperature", "--method", "lm"),
)

SETS = {
    "ur5": RealSet(
        "ur5",
        "ur5",
        "jacobi_ur5",
        "jacobi_ur5_lasertracker_grid.csv",
        None,
        "kfold",
        1,
        models=(
            ("registration", ("--model", "frame+tool")),
            ("complete", ("--model", "complete", "--method", "lm")),
            ("complete+compliance", ("--model", "complete", "--compliance", "--method", "lm")),
            *TERMS,
            ("auto (default)", ("--model", "auto")),
        ),
    ),
    "wam": RealSet(
        "wam",
        "wam",
        "jacobi_wam",
        "jacobi_wam_lasertracker_grid.csv",
        None,
        "kfold",
        1,
        models=(
            ("registration", ("--model", "registration")),
            ("dh", ("--model", "dh", "--method", "lm")),
            ("complete", ("--model", "complete", "--method", "lm")),
            *TERMS,
            ("auto (default)", ("--model", "auto")),
        ),
    ),
    "ur10": RealSet(
        "ur10",
        "ur10",
        "landgraf_ur10",
        "landgraf_ur10_leica_series_c_random_poses.csv",
        None,
        "split",
        1,
        fraction=0.5,
        figure="rms",
        register_every=10,
        models=(
            ("registration", ("--model", "frame+tool")),
            ("complete", ("--model", "complete", "--method", "lm")),
            ("complete+compliance", ("--model", "complete", "--compliance", "--method", "lm")),
            *TERMS,
            DRIFT_TERM,  # series C's temperature_c varies (benchmarks/bench_drift.py)
            ("auto (default)", ("--model", "auto")),
        ),
    ),
    "tiago": RealSet(
        "tiago",
        "tiago",
        "figaroh_tiago",
        "figaroh_tiago_mocap_training_2021-11-30.csv",
        "figaroh_tiago_mocap_validation_2021-11-26.csv",
        "files",
        1,
        figure="rms",
        models=(
            ("registration", ("--model", "registration")),
            ("complete", ("--model", "complete", "--method", "lm")),
            ("complete+compliance", ("--model", "complete", "--compliance", "--method", "lm")),
            ("auto (default)", ("--model", "auto")),
        ),
    ),
    "ur10e": RealSet(
        "ur10e",
        "ur10e",
        "figaroh_ur10e",
        "figaroh_ur10e_calibration.csv",
        None,
        "split",
        2,
        fraction=7 / 23,
        figure="rms",
        models=(
            ("registration", ("--model", "frame+tool")),
            ("complete", ("--model", "complete", "--method", "lm")),
            ("auto (default)", ("--model", "auto")),
        ),
    ),
}


def _data_lines(path: Path) -> tuple[str, list[str]]:
    """The file's header line and its data lines, verbatim (blank lines dropped)."""
    lines = path.read_text(encoding="utf-8-sig").splitlines()
    body = [line for line in lines[1:] if line.strip()]
    return lines[0], body


def _subset(path: Path, index: np.ndarray, folder: Path, name: str) -> Path:
    """Write the header and the data lines ``index`` (0-based) of ``path`` to ``folder/name``."""
    header, body = _data_lines(path)
    out = folder / name
    out.write_text("\n".join([header, *(body[i] for i in index)]) + "\n", encoding="utf-8")
    return out


def _study(*args: str) -> str:
    """Run ``python -m study ARGS``; return its stdout (raise with its stderr on failure)."""
    done = subprocess.run(
        [sys.executable, "-m", "study", *args], capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        raise RuntimeError(f"study {' '.join(args)}: {done.stderr.strip()}")
    return done.stdout


def _read_predictions(path: Path) -> dict[str, np.ndarray]:
    """The columns of a ``study predict`` CSV (numeric ones), by name."""
    lines = path.read_text(encoding="utf-8").splitlines()
    names = lines[0].split(",")
    rows = [line.split(",") for line in lines[1:]]
    out = {}
    for j, name in enumerate(names):
        try:
            out[name] = np.array([float(r[j]) for r in rows])
        except ValueError:
            continue
    return out


def _train_cv_mm(cal: Path, figure: str) -> float | None:
    """The training rows' own 5-fold cross-validated figure from ``cal/report.json``.

    The report's ``cross_validation`` (refitted folds, up to 1000 training rows), else
    σ_new's (``new_measurement``: one-step folds above 100 rows); where the folder keeps
    a residual map, σ_new's figure with the folds' maps (the map is part of the model).
    """
    report = json.loads((cal / "report.json").read_text())
    key = "mean_mm" if figure == "mean" else "rms_mm"
    new = (report.get("new_measurement") or {}).get("cross_validation") or {}
    if (cal / "residual_map.npz").is_file() and f"with_map_{key}" in new:
        return float(new[f"with_map_{key}"])
    value = (report.get("cross_validation") or {}).get(key, new.get(key))
    return None if value is None else float(value)


def _fit_and_judge(
    spec: RealSet, flags: tuple[str, ...], train: Path, judge: Path, work: Path, tag: str
) -> tuple[dict[str, np.ndarray], float | None, Path]:
    """Calibrate on ``train``, predict ``judge``: the prediction columns, the training CV, the folder."""
    cal = work / f"cal_{tag}"
    _study(
        "calibrate",
        "--robot",
        spec.robot,
        "--measurements",
        str(train),
        "--mapping",
        spec.mapping,
        *UNKNOWN,
        "--seed",
        str(spec.seed),
        "--quiet",
        *flags,
        "--out",
        str(cal),
    )
    out = work / f"pred_{tag}.csv"
    _study(
        "predict",
        "--calibration",
        str(cal),
        "--measurements",
        str(judge),
        "--mapping",
        spec.mapping,
        "--out",
        str(out),
    )
    return _read_predictions(out), _train_cv_mm(cal, spec.figure), cal


def _folds(spec: RealSet, source: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """(train, judge) row indices per protocol."""
    n = len(_data_lines(source)[1])
    if spec.protocol == "kfold":
        folds = fold_indices(n, 5, seed=spec.seed)
        every = np.arange(n)
        return [(np.setdiff1d(every, f), f) for f in folds]
    train, judge = split_rows(n, spec.fraction, seed=spec.seed)
    return [(train, judge)]


def _summary(errors: np.ndarray, sigma_new: np.ndarray | None) -> dict[str, float | None]:
    ratio = None if sigma_new is None else float(np.mean(errors**2 / sigma_new**2))
    return {
        "mean_mm": float(np.mean(errors)),
        "rms_mm": float(np.sqrt(np.mean(errors**2))),
        "e2_over_sigma_new2": ratio,
    }


def _run_model(spec: RealSet, flags: tuple[str, ...], source: Path, work: Path, label: str) -> dict:
    """One model row: every fold fitted and judged; the figures over all judged rows."""
    errors, sigmas, cvs, cals = [], [], [], []
    start = time.perf_counter()
    if spec.protocol == "files":
        judge = shared_file(spec.judge_file or "")
        columns, cv, cal = _fit_and_judge(spec, flags, source, judge, work, label)
        errors.append(columns["error_mm"])
        sigmas.append(columns.get("sigma_new_mm"))
        cvs.append(cv)
        cals.append((cal, None))
    else:
        for k, (train, judge) in enumerate(_folds(spec, source)):
            train_file = _subset(source, train, work, f"train_{label}_{k}.csv")
            judge_file = _subset(source, judge, work, f"judge_{label}_{k}.csv")
            columns, cv, cal = _fit_and_judge(
                spec, flags, train_file, judge_file, work, f"{label}_{k}"
            )
            errors.append(columns["error_mm"])
            sigmas.append(columns.get("sigma_new_mm"))
            cvs.append(cv)
            cals.append((cal, judge))
    sigma = None if any(s is None for s in sigmas) else np.concatenate(sigmas)
    row = {"model": label, "flags": list(flags), **_summary(np.concatenate(errors), sigma)}
    row["train_cv_mm"] = None if None in cvs else float(np.mean(cvs))
    row["seconds"] = round(time.perf_counter() - start, 1)
    row["_cals"] = cals
    return row


def _registered(spec: RealSet, row: dict, source: Path, work: Path) -> dict:
    """Re-register the fitted calibration on every n-th judged row; judge the other judged rows."""
    cal, judge = row["_cals"][0]
    every = np.arange(len(judge))
    used = every[:: spec.register_every]
    rest = np.setdiff1d(every, used)
    reg_file = _subset(source, judge[used], work, "register.csv")
    rest_file = _subset(source, judge[rest], work, "register_judge.csv")
    new = work / "cal_registered"
    _study(
        "register",
        "--calibration",
        str(cal),
        "--measurements",
        str(reg_file),
        "--mapping",
        spec.mapping,
        "--out",
        str(new),
    )
    out = work / "pred_registered.csv"
    _study(
        "predict",
        "--calibration",
        str(new),
        "--measurements",
        str(rest_file),
        "--mapping",
        spec.mapping,
        "--out",
        str(out),
    )
    columns = _read_predictions(out)
    summary = _summary(columns["error_mm"], columns.get("sigma_new_mm"))
    label = f"{row['model']}, re-registered on every {spec.register_every}th judged row"
    return {"model": label, "flags": row["flags"], **summary, "train_cv_mm": None, "seconds": None}


def shared_file(name: str) -> Path:
    """A file of the shared data folder (exits with a line naming it when absent)."""
    folder = data_dir()
    path = None if folder is None else folder / name
    if path is None or not path.is_file():
        sys.exit(f"bench_real: {name} not found (set $STUDY_SHARED_DATA to shared/data)")
    return path


def run_set(spec: RealSet, work: Path, only: list[str] | None = None) -> list[dict]:
    """Every model row of one set (and the re-registered row where the protocol has one)."""
    source = shared_file(spec.train_file)
    rows = []
    for label, flags in spec.models:
        if only and label.split()[0] not in only:
            continue
        folder = work / spec.name / label.split()[0]
        folder.mkdir(parents=True, exist_ok=True)
        row = _run_model(spec, flags, source, folder, label.split()[0])
        row["model"] = label
        rows.append(row)
        print(
            f"  {spec.name} {label}: {row['mean_mm']:.4f} mean, {row['rms_mm']:.4f} RMS mm, "
            f"train CV {_fmt(row['train_cv_mm'], 4)}, E[e2/s_new2] "
            f"{_fmt(row['e2_over_sigma_new2'], 2)} ({row['seconds']} s)",
            flush=True,
        )
        # the default row, and every row with a residual map (study register carries it)
        if spec.register_every and (label.startswith("auto") or "--residual-map" in flags):
            rows.append(_registered(spec, row, source, folder))
    for row in rows:
        row.pop("_cals", None)
    return rows


def _fmt(value: float | None, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def print_table(results: dict[str, list[dict]]) -> None:
    """The table: per set and model, the judged figure beside the training CV and the published one."""
    print(
        "| set | protocol | model | train CV | judged mean mm | judged RMS mm | "
        "E[e²/σ_new²] | published |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, rows in results.items():
        spec = SETS[name]
        published, what = PUBLISHED[name]
        fitted = [r for r in rows if r["train_cv_mm"] is not None]
        best = min(fitted, key=lambda r: r["train_cv_mm"])["model"] if fitted else None
        for row in rows:
            mark = " (best by train CV)" if row["model"] == best else ""
            print(
                f"| {name} | {spec.protocol}, seed {spec.seed} | {row['model']}{mark} | "
                f"{_fmt(row['train_cv_mm'])} | {_fmt(row['mean_mm'])} | {_fmt(row['rms_mm'])} | "
                f"{_fmt(row['e2_over_sigma_new2'], 2)} | {_fmt(published)} ({what}) |"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets", nargs="*", default=list(SETS), choices=list(SETS))
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    parser.add_argument(
        "--models", nargs="*", help="only these model rows (first word of the label)"
    )
    args = parser.parse_args()
    os.environ.setdefault("PYTHONHASHSEED", "0")
    results = {}
    with tempfile.TemporaryDirectory(prefix="bench_real_") as tmp:
        for name in args.sets:
            print(f"{name}: {SETS[name].protocol}", flush=True)
            results[name] = run_set(SETS[name], Path(tmp), args.models)
    print_table(results)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
