"""σ_new's leftover τ² from refitted folds and from one-step folds, on simulated cells.

Each cell: a true robot (``default_truth``: the UR5 factory-like, a chain's drawn errors)
measured at N random configurations with 0.05 mm of noise per axis, the ``complete``
model with the measurement frame and the tool point unknown fitted with FAST_SETTINGS
on those rows; τ² per axis from 5-fold CV residuals, the folds refitted
(:func:`study.calibration.cv_residuals`) or one Gauss-Newton step from the full fit
(:func:`study.calibration.step_cv_residuals`); then E[|e|²/σ_new²] on 1000 fresh
measured rows of the same truth, σ_new² = trace(J C Jᵀ) + Σ τ² (1 when σ_new is honest).
The truth is known, so the row count above which one-step folds replace refitted ones
(``STEP_SIGMA_ROWS``) is fixed here, never on real data.

Usage:
    python benchmarks/bench_sigma_steps.py [--robots ur5 z1] [--rows 30 50 100 200 1000 3000]
        [--seeds 0 1 2] [--candidate NAME]   (OMP_NUM_THREADS=1 on a shared machine)
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from study import load_robot
from study.calibration import (
    FAST_SETTINGS,
    calibrate_model,
    cv_residuals,
    leftover_variance,
    model_for,
    point_covariance,
    sigma_new_mm,
    step_cv_residuals,
)
from study.measurements import Measurements
from study.models import model_family
from study.simulation import default_truth, make_truth

NOISE_M = 5e-5
FRESH = 1000
K = 5


def _measured(robot, truth, n: int, rng: np.random.Generator) -> Measurements:
    q = robot.sample_configurations(n, rng)
    points = truth.tool_pose(q, 0.0)[:, :3, 3] + rng.normal(0, NOISE_M, (n, 3))
    return Measurements.from_arrays(q, points)


def _factory(robot, candidate: str | None):
    """``complete`` with the frame and tool unknown, or a candidate of the robot's family."""
    if candidate is not None:
        return model_family(robot).candidates(robot, "unknown", "unknown")[candidate]
    return lambda r, m: model_for(r, m, "complete", "unknown", "unknown")[0]


def cell(robot, n: int, seed: int, candidate: str | None = None) -> dict:
    """One simulated cell: τ (mm, per axis) and E on fresh rows, refitted and one-step."""
    rng = np.random.default_rng(seed)
    truth = make_truth(robot, default_truth(robot), rng)
    data, fresh = _measured(robot, truth, n, rng), _measured(robot, truth, FRESH, rng)
    factory = _factory(robot, candidate)
    result = calibrate_model(robot, data, FAST_SETTINGS, factory(robot, data))
    error = fresh.positions_m - result.model.positions(fresh.q, result.x)
    model_part = point_covariance(result.model, result.x, result.covariance, fresh.q)
    out: dict = {"robot": robot.name, "rows": n, "seed": seed, "p": int(result.identified.sum())}
    for name, how in (("refit", cv_residuals), ("step", step_cv_residuals)):
        start = time.process_time()
        cv = how(robot, data, factory, K, seed, FAST_SETTINGS)
        out[f"{name}_cpu_s"] = time.process_time() - start
        tau2 = leftover_variance(cv, np.zeros((n, 3)))
        sigma = sigma_new_mm(model_part, tau2) * 1e-3
        out[f"{name}_tau_mm"] = np.sqrt(tau2) * 1e3
        out[f"{name}_tau2_sum_mm2"] = float(np.sum(tau2)) * 1e6
        out[f"{name}_E"] = float(np.mean(np.sum(error**2, axis=1) / sigma**2))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["ur5", "z1"])
    parser.add_argument("--rows", type=int, nargs="+", default=[30, 50, 100, 200, 1000, 3000])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--candidate", help="a candidate of the robot's family (default: complete)")
    args = parser.parse_args()
    print(
        f"{'robot':<6} {'rows':>5} {'seed':>4} {'p':>3} {'tau2 refit':>10} {'tau2 step':>10} "
        f"{'rel diff':>8} {'se(tau2)':>8} {'E refit':>8} {'E step':>8} {'cpu refit':>9} {'cpu step':>8}"
    )
    for name in args.robots:
        robot = load_robot(name)
        for n in args.rows:
            for seed in args.seeds:
                c = cell(robot, n, seed, args.candidate)
                refit, step = c["refit_tau2_sum_mm2"], c["step_tau2_sum_mm2"]
                # τ² per axis from 3n/3 = n residuals: relative standard error √(2/n) each
                se = refit * np.sqrt(2 / n) / np.sqrt(3)
                print(
                    f"{name:<6} {n:>5} {seed:>4} {c['p']:>3} {refit:>10.6f} {step:>10.6f} "
                    f"{(step - refit) / refit:>8.1e} {se:>8.6f} {c['refit_E']:>8.4f} "
                    f"{c['step_E']:>8.4f} {c['refit_cpu_s']:>9.1f} {c['step_cpu_s']:>8.1f}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
