"""Planned poses against random feasible ones: predicted and measured error at A/B and over the workspace.

    python benchmarks/bench_plan.py [--seeds 4] [--candidates 5000] [--plot plan.png]

The true robot is a real UR5 factory calibration (``factory:tungkw``, from shared/data), the
model ``complete``, the noise 0.02 mm per axis. Candidates: 5000 feasible poses (joint limits,
no self-collision, 5 cm above the mounting plane). For N = 10, 15, 20, 25, 50:

- planned: greedy + exchange, then the GA seeded with them (criterion ``targets``: the
  predicted RMS error at the paper's A and B, tool down);
- random: N of the feasible candidates, drawn afresh for each noise seed.

Each (set, seed) is measured and calibrated (least squares, linear loss: the first-order
setting); the error is |true − predicted| at A and B (RMS of the two) and over 500 fresh
feasible poses (RMS). Predicted figures are first order: σ² = trace of the position
covariance. "planning 15 of 5000" is timed end to end (:func:`study.planning.plan`).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from study import load_robot
from study.calibration import CalibrationSettings, calibrate
from study.kinematics import sample_feasible
from study.measurements import Measurements
from study.models import Parameterization
from study.planning import (
    DesignSpace,
    GASettings,
    default_targets_q,
    exchange,
    greedy,
    plan,
    run_ga,
)
from study.simulation import MeasuringDevice, make_truth

NOISE_M = 2e-5
POSES = (10, 15, 20, 25, 50)


def measured_errors_mm(robot, model, truth, q, targets_q, workspace_q, seed):
    """RMS error (mm) at the targets and over the workspace after one calibration at q."""
    positions, _, _ = MeasuringDevice(noise_m=NOISE_M).measure(
        truth.tool_pose(q), np.random.default_rng(seed)
    )
    settings = CalibrationSettings(method="lm", loss="linear")
    result = calibrate(
        robot, Measurements.from_arrays(q, positions), settings, model, progress=False
    )
    out = []
    for poses in (targets_q, workspace_q):
        error = model.positions(poses, result.x) - truth.tool_position(poses)
        out.append(float(np.sqrt(np.mean(np.sum(error**2, axis=1)))) * 1e3)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--candidates", type=int, default=5000)
    parser.add_argument("--plot", default=None, help="write the figure here (PNG)")
    args = parser.parse_args()
    robot = load_robot("ur5")
    clock = time.perf_counter()
    timed = plan(robot, 15, candidates=args.candidates, seed=0)
    print(
        f"planning 15 of {args.candidates} candidates: {time.perf_counter() - clock:.1f} s "
        f"({', '.join(f'{k} {v:.2f}' for k, v in timed.timing_s.items())})"
    )
    model = Parameterization(robot, "complete")
    candidates = sample_feasible(robot, args.candidates, np.random.default_rng([0, 0]))
    targets_q = default_targets_q(robot)
    space = DesignSpace(model, candidates, targets_q, NOISE_M)
    workspace_q = sample_feasible(robot, 500, np.random.default_rng(99))
    truth = make_truth(robot, "factory:tungkw", np.random.default_rng(0))
    rows = []
    print(
        f"{'N':>3} {'set':>8} {'pred A/B':>9} {'meas A/B':>9} {'pred ws':>8} {'meas ws':>8}  (mm; median of seeds)"
    )
    for n in POSES:
        seed_set = exchange(space, greedy(space, n))
        planned = run_ga(space, n, [greedy(space, n), seed_set], GASettings(seed=0)).best
        rng = np.random.default_rng(n)
        for label in ("planned", "random"):
            predicted, measured = [], []
            for seed in range(args.seeds):
                chosen = (
                    planned
                    if label == "planned"
                    else rng.choice(space.n_candidates, n, replace=False)
                )
                q = candidates[chosen]
                at_targets = space.predicted_sigma_m(chosen)
                over_ws = space.predicted_sigma_m(chosen, workspace_q)
                predicted.append(
                    [np.sqrt(np.mean(at_targets**2)) * 1e3, np.sqrt(np.mean(over_ws**2)) * 1e3]
                )
                measured.append(
                    measured_errors_mm(
                        robot, model, truth, q, targets_q, workspace_q, 1000 * n + seed
                    )
                )
            p, m = np.median(predicted, axis=0), np.median(measured, axis=0)
            rows.append((n, label, *p, *m))
            print(f"{n:>3} {label:>8} {p[0]:9.4f} {m[0]:9.4f} {p[1]:8.4f} {m[1]:8.4f}")
    if args.plot:
        plot(rows, args.plot)


def plot(rows, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from study.viz import save_figure

    figure = Figure(figsize=(6.4, 4.2))
    axes = figure.add_subplot()
    for label, color in (("planned", "tab:blue"), ("random", "tab:orange")):
        data = np.array([r[2:] for r in rows if r[1] == label])
        ns = [r[0] for r in rows if r[1] == label]
        axes.plot(ns, data[:, 0], "--", color=color, label=f"{label}: predicted at A/B")
        axes.plot(ns, data[:, 2], "o-", color=color, label=f"{label}: measured at A/B")
    axes.set_xlabel("poses measured")
    axes.set_ylabel("RMS position error at A and B (mm)")
    axes.set_yscale("log")
    axes.grid(True, alpha=0.3)
    axes.legend()
    figure.tight_layout()
    save_figure(figure, path)


if __name__ == "__main__":
    main()
