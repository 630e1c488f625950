"""How many rows does the residual map's hyperparameter fit need? Simulated cells.

    python benchmarks/bench_hyper_rows.py [--robots ur5,z1] [--truths harmonic,compliant]
        [--rows 2000] [--seeds 0] [--hyper-rows 800,400,300,200] [--fresh 1000]

The residual map (:func:`study.calibration.fit_residual_map`) fits its GP's
hyperparameters by maximum marginal likelihood on at most
:data:`study.calibration.HYPER_ROWS` seeded training rows (a computational shortcut: the
weights use every row). This bench fixes that number where the truth is known: cells of
``benchmarks/bench_choice.py`` (UR5 or Z1, known frame and tool, 0.02 mm noise, its
``harmonic`` or ``compliant`` truth) whose fitted model is the rigid ``complete`` one, so
a smooth non-geometric residual is left for the map. For each ``--hyper-rows`` value:
the map's 5-fold CV gain on the training rows (one-step folds, as ``study calibrate``
estimates it above :data:`study.calibration.STEP_SIGMA_ROWS` rows: mean |e| without the
map minus with it, mm), the fresh-row RMS error of the model with the map against the
noise-free truth (mm; ``--fresh`` new poses), and the CPU seconds of the hyperparameter
fit. Printed: one line per cell and value, then per value the largest change of the CV
gain and of the fresh RMS against the first value's (the reference).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_choice import cell_data, pool

from study import load_robot
from study.calibration import (
    FAST_SETTINGS,
    calibrate_model,
    cv_summary,
    fit_residual_map,
    model_inputs,
    step_cv_residuals,
)
from study.measurements import Measurements


def run_cell(robot, kind, n, seed, values, fresh):
    """The lines of one cell: the map at each hyper-rows value."""
    train, _, q_fresh, truth_points = cell_data(robot, kind, n, seed, fresh)
    factory = pool(robot)["complete"]
    result = calibrate_model(robot, train, FAST_SETTINGS, factory(robot, train))
    model, x = result.model, result.x
    inside = train.positions_m - model.positions(model_inputs(model, train), x)
    probe = Measurements.from_arrays(q_fresh, truth_points)
    predicted = model.positions(model_inputs(model, probe), x)
    lines = []
    for value in values:
        start = time.process_time()
        fitted = fit_residual_map(
            train.q, inside, seed, n_joints=train.q.shape[1], hyper_rows=value
        )
        seconds = time.process_time() - start
        hyper = (fitted.constant, fitted.length_scales, fitted.noise)
        cv = cv_summary(step_cv_residuals(robot, train, factory, 5, seed, FAST_SETTINGS, hyper))
        mean, _ = fitted.predict(q_fresh)
        error = np.linalg.norm(predicted + mean - truth_points, axis=1)
        lines.append(
            {
                "robot": robot.name,
                "truth": kind,
                "rows": n,
                "seed": seed,
                "hyper_rows": value,
                "cv_without_mm": cv["mean_mm"],
                "cv_gain_mm": cv["mean_mm"] - cv["with_map_mean_mm"],
                "fresh_without_mm": float(
                    np.sqrt(np.mean(np.sum((predicted - truth_points) ** 2, 1)))
                )
                * 1e3,
                "fresh_mm": float(np.sqrt(np.mean(error**2))) * 1e3,
                "seconds": seconds,
            }
        )
    return lines


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robots", default="ur5,z1")
    p.add_argument("--truths", default="harmonic,compliant")
    p.add_argument("--rows", default="2000")
    p.add_argument("--seeds", default="0")
    p.add_argument("--hyper-rows", default="800,400,300,200")
    p.add_argument("--fresh", type=int, default=1000)
    a = p.parse_args()
    values = [int(v) for v in a.hyper_rows.split(",")]
    print(
        "| robot | truth | rows | seed | hyper rows | CV mean mm (no map) | CV gain mm | "
        "fresh RMS mm (no map) | fresh RMS mm (map) | hyper CPU s |"
    )
    cells = []
    for name in a.robots.split(","):
        robot = load_robot(name)
        for kind in a.truths.split(","):
            for n in (int(v) for v in a.rows.split(",")):
                for seed in (int(v) for v in a.seeds.split(",")):
                    lines = run_cell(robot, kind, n, seed, values, a.fresh)
                    cells.append(lines)
                    for line in lines:
                        print(
                            "| {robot} | {truth} | {rows} | {seed} | {hyper_rows} | "
                            "{cv_without_mm:.5f} | {cv_gain_mm:.5f} | {fresh_without_mm:.5f} | "
                            "{fresh_mm:.5f} | {seconds:.1f} |".format(**line),
                            flush=True,
                        )
    for i, value in enumerate(values[1:], start=1):
        gain = max(abs(cell[i]["cv_gain_mm"] - cell[0]["cv_gain_mm"]) for cell in cells)
        fresh = max(abs(cell[i]["fresh_mm"] / cell[0]["fresh_mm"] - 1) for cell in cells)
        cpu = sum(cell[i]["seconds"] for cell in cells) / sum(cell[0]["seconds"] for cell in cells)
        print(
            f"hyper rows {value} against {values[0]}: CV gain moves by at most {gain:.5f} mm, "
            f"fresh RMS by at most {100 * fresh:.2f}%, hyperparameter CPU x{cpu:.2f}"
        )


if __name__ == "__main__":
    main()
