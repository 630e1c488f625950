"""Beyond the grid: fit on a joint's inner range, judge at its edges (the real UR5 grid).

    python benchmarks/bench_edges.py [--joints 1,2,3,4,5,6] [--orders 0,2,4] [--split-out DIR]
        [--free]

The grid's 5-fold CV (``bench_real.py``) judges rows inside the ranges the fit saw. Here,
for each joint j, the rows whose q_j lies between its 10th and 90th percentiles are
fitted (800 rows) and the other 200, beyond them, judged: each model is
``complete+frame+tool`` (unknown frame and marker, as the README's command) with K =
``--orders`` harmonics of every joint (0: none), fitted by least squares
(``--method lm``). Printed: per joint and K, the training RMS and the edge rows' RMS and
mean |e|, mm. ``--split-out DIR`` also writes joint 3's inner and edge rows as
``inner.csv`` and ``edge.csv`` (the file's own columns) for the CLI's ``calibrate`` /
``predict`` (docs/real-data.md, "Beyond the training postures").

The harmonics carry their prior (:meth:`study.models.HarmonicModel.term_prior_sigma`,
HARMONIC_PRIOR / k² weighed against the fit's own noise); ``--free`` fits them without it
(every σ_j inf), as the package did before: the baseline each line stands beside.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from study import load_robot
from study.calibration import CalibrationSettings, calibrate_model, model_inputs
from study.calibration._auto import harmonic_factory
from study.measurements import read_measurements
from study.models import model_family
from study.resources import data_dir

GRID = "jacobi_ur5_lasertracker_grid.csv"
LM = CalibrationSettings(method="lm", loss="linear")
QUANTILES = (0.1, 0.9)


def inner_rows(q: np.ndarray) -> np.ndarray:
    """Boolean (N,): the rows whose q lies between its 10th and 90th percentiles."""
    low, high = np.quantile(q, QUANTILES)
    return (q >= low) & (q <= high)


def _rms_mm(error_m: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(error_m**2, axis=1)))) * 1e3


def edge_line(robot, rows, joint: int, order: int, pool) -> str:
    """One joint's and order's line: training RMS, edge RMS and mean |e| (mm)."""
    inside = inner_rows(rows.q[:, joint])
    train, edge = rows.subset(np.flatnonzero(inside)), rows.subset(np.flatnonzero(~inside))
    base = pool["complete+frame+tool"]
    factory = base if order == 0 else harmonic_factory(base, order)
    result = calibrate_model(robot, train, LM, factory(robot, train))
    model, x = result.model, result.x
    fitted = model.positions(model_inputs(model, train), x) - train.positions_m
    error = model.positions(model_inputs(model, edge), x) - edge.positions_m
    mean = float(np.mean(np.linalg.norm(error, axis=1))) * 1e3
    return (
        f"| {joint + 1} | {order} | {len(train)} | {_rms_mm(fitted):.4f} | {len(edge)} | "
        f"{_rms_mm(error):.4f} | {mean:.4f} |"
    )


def load_grid():
    """``(robot, rows, pool)``: the UR5, the grid's rows, the candidates with an unknown frame
    and marker; None (with a message) where the grid is not found."""
    folder = data_dir()
    if folder is None or not (folder / GRID).is_file():
        print(f"skipped: {GRID} not found (set $STUDY_SHARED_DATA to the shared data folder)")
        return None
    robot = load_robot("ur5")
    rows = read_measurements(folder / GRID, mapping="jacobi_ur5", robot=robot, frame="device")
    return robot, rows, model_family(robot).candidates(robot, "unknown", "unknown")


def free_harmonics() -> None:
    """Fit harmonics without their least-squares prior (the baseline): σ_j inf."""
    from study.models import HarmonicModel

    def free(self: HarmonicModel) -> np.ndarray:
        return np.full(self.n - self.n_base, np.inf)

    HarmonicModel.own_term_prior_sigma = free  # type: ignore[method-assign]


def write_split(path: Path, out: Path, joint: int, q: np.ndarray) -> None:
    """The grid's rows inside and beyond joint ``joint``'s range, as two CSVs in ``out``."""
    with path.open(newline="", encoding="utf-8") as handle:
        head, *body = list(csv.reader(handle))
    inside = inner_rows(q)
    out.mkdir(parents=True, exist_ok=True)
    for name, keep in (("inner.csv", inside), ("edge.csv", ~inside)):
        with (out / name).open("w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle)
            writer.writerow(head)
            writer.writerows(row for row, k in zip(body, keep, strict=True) if k)


def main() -> int:
    """Print the table; exit 0 (skipping, with a message, when the grid is absent)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--joints", default="1,2,3,4,5,6")
    p.add_argument("--orders", default="0,2,4")
    p.add_argument("--split-out", type=Path)
    p.add_argument("--free", action="store_true", help="the harmonics without their prior")
    a = p.parse_args()
    if a.free:
        free_harmonics()
    grid = load_grid()
    if grid is None:
        return 0
    robot, rows, pool = grid
    if a.split_out is not None:
        write_split(data_dir() / GRID, a.split_out, 2, rows.q[:, 2])
    print(
        "| joint | harmonics K | fitted rows | training RMS mm | edge rows | edge RMS mm | edge mean mm |"
    )
    print("|---|---|---|---|---|---|---|")
    for joint in (int(v) - 1 for v in a.joints.split(",")):
        for order in (int(v) for v in a.orders.split(",")):
            print(edge_line(robot, rows, joint, order, pool), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
