"""The drift with temperature on the real UR10 (series C): what it fits, and whether CV takes it.

    python benchmarks/bench_drift.py     # about 3 CPU minutes

PROTOCOL (as ``bench_real.py``'s UR10 row): the training rows ``split_rows(2773, 0.5,
seed=1)[0]`` of ``landgraf_ur10_leica_series_c_random_poses.csv`` read with its shipped
mapping (``temperature_c`` = ``measurement_temperature``), the model
``complete+frame+tool`` with and without :class:`study.models.DriftModel` (temperature),
5-fold CV seed 1, the rule ``one_se`` of ``--model auto``. The judged rows are never
read. Printed: the temperature column (values, spread, correlation with the file order),
α ± σ of the fit on every training row, the residuals' mean per temperature level
without the drift, and the rule's table.
"""

from __future__ import annotations

import numpy as np

from study import load_robot
from study.calibration import (
    FAST_SETTINGS,
    calibrate_model,
    choose_model,
    drift_candidates,
    model_inputs,
    split_rows,
)
from study.measurements import read_measurements
from study.models import CANDIDATES
from study.resources import data_dir

FILE = "landgraf_ur10_leica_series_c_random_poses.csv"
BASE = "complete+frame+tool"


def main() -> None:
    robot = load_robot("ur10")
    path = data_dir() / FILE
    every = read_measurements(path, mapping="landgraf_ur10", robot=robot, frame="device")
    train, _ = split_rows(len(every), 0.5, 1)
    rows = every.subset(train)
    t = rows.temperature_c
    print(f"{FILE}: {len(rows)} training rows; temperature_c {t.min():.2f}-{t.max():.2f} °C, ")
    print(
        f"  sd {t.std():.3f} K, {np.unique(t).size} values, corr with row {np.corrcoef(t, train)[0, 1]:.2f}"
    )
    candidates = {BASE: CANDIDATES[BASE]}
    candidates |= drift_candidates(BASE, candidates, rows)
    (name,) = set(candidates) - {BASE}
    fit = calibrate_model(robot, rows, FAST_SETTINGS, candidates[name](robot, rows))
    print(
        f"{name}: alpha {fit.x[-1]:.3g} ± {fit.std[-1]:.2g} 1/K about {fit.model.reference:.3f} °C"
    )  # type: ignore[attr-defined]
    plain = calibrate_model(robot, rows, FAST_SETTINGS, candidates[BASE](robot, rows))
    residual = rows.positions_m - plain.model.positions(model_inputs(plain.model, rows), plain.x)
    for level in np.unique(t):
        at = t == level
        mean = np.round(residual[at].mean(axis=0) * 1e3, 3)
        print(f"  {BASE} residual at {level:.3f} °C ({at.sum()} rows): mean {mean} mm")
    choice = choose_model(robot, rows, candidates, k=5, seed=1, rule="one_se")
    for row in choice["table"]:
        print(
            "  " + ", ".join(f"{k} {v}" for k, v in row.items() if not isinstance(v, list | dict))
        )
    print(f"one_se chooses: {choice['chosen']}")


if __name__ == "__main__":
    main()
