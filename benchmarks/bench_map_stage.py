"""Stage 3 of ``--model auto``: the map over the last stage's choice, or over every stage's?

    python benchmarks/bench_map_stage.py [--robots ur5,z1] [--rows 150,400]
        [--truths harmonic,compliant,smooth,harmonic+smooth,fractional,coupled] [--seeds 0] [--fresh 500]

Simulated cells of ``benchmarks/bench_choice.py`` (known frame and tool, 0.02 mm noise,
uniform joint samples; the truth known), and two more truths: ``smooth``, the geometric
truth plus a coupled smooth error no parametric term models (``SMOOTH_M`` ×
(sin(q2 + q3), cos(q1), sin(q2 + q4)), m, as tests/calibration/test_auto_rule.py's),
``harmonic+smooth``, both, and two joint-angle errors no term models exactly but one may
take in part: ``fractional``, a transmission error of 1.5 cycles per turn on joints 1-5
(``JOINT_RAD`` sin(1.5 q_j + j)), and ``coupled``, joint 2 and 3 errors that follow the
other joint (``JOINT_RAD`` (sin q3, cos q2)). Stages 1 and 2 run as ``--model auto`` runs them
(``model_for``: one-SE on one-step folds); stage 3 then weighs the residual map, each
candidate fitted on every training row (:data:`FAST_SETTINGS`), its map
(:func:`fit_residual_map`) on its residuals, its CV with the map as ``study calibrate``
computes it (one-step folds, each fold's map its own hyperparameters):

- ``last`` (until the eleventh session): the stage-2 choice S2 against S2+map;
- ``every``: also the stage-1 choice S1 with its map where S2 added a term to it
  (:func:`study.calibration._auto.choose_map_stage` on the three lines).

Each line is judged on ``--fresh`` new poses against the noise-free truth: fresh RMS of
what each variant chose over the best of the (two or three) lines. Where S2 is S1 (no
term chosen) the variants are one. Printed: a line per cell, then per variant the mean
and worst ratio.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_choice import NOISE_M, _points, choose, factory_of, pool, truth_of

from study import load_robot
from study.calibration import (
    FAST_SETTINGS,
    PER_FOLD,
    calibrate_model,
    effective_parameters,
    fit_residual_map,
    model_inputs,
    step_cv_residuals,
)
from study.calibration._auto import choose_map_stage, map_stage_lines
from study.measurements import Measurements

#: The amplitude of the ``smooth`` truth's field, m (ten times the noise per axis).
SMOOTH_M = 2e-4
#: The amplitude of the ``fractional`` and ``coupled`` joint errors, rad.
JOINT_RAD = 5e-4


def joint_error(kind: str, q: np.ndarray) -> np.ndarray:
    """(N, n) rad: the ``fractional`` or ``coupled`` truth's joint-angle error (else 0)."""
    error = np.zeros_like(q)
    if kind == "fractional":
        for j in range(5):
            error[:, j] = JOINT_RAD * np.sin(1.5 * q[:, j] + j)
    elif kind == "coupled":
        error[:, 1], error[:, 2] = JOINT_RAD * np.sin(q[:, 2]), JOINT_RAD * np.cos(q[:, 1])
    return error


def smooth_field(q: np.ndarray) -> np.ndarray:
    """(N, 3) m: the ``smooth`` truth's coupled error at joint angles q (N, n)."""
    return SMOOTH_M * np.column_stack(
        [np.sin(q[:, 1] + q[:, 2]), np.cos(q[:, 0]), np.sin(q[:, 1] + q[:, 3])]
    )


def cell(robot, kind: str, n: int, seed: int, fresh: int):
    """(training rows, fresh q, fresh truth points) of a cell."""
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(n + fresh, rng)
    base = kind.removesuffix("+smooth")
    base = "geometric" if base in ("smooth", "fractional", "coupled") else base
    probe = Measurements.from_arrays(q[:n], np.zeros((n, 3)), source="probe")
    model, x = truth_of(robot, base, seed, probe)
    points = _points(model, x, q + joint_error(kind, q))
    if kind.endswith("smooth"):
        points = points + smooth_field(q)
    noisy = points[:n] + rng.normal(0, NOISE_M, (n, 3))
    return Measurements.from_arrays(q[:n], noisy, source=f"<{kind} truth>"), q[n:], points[n:]


def stage_lines(robot, train, name, seed, q_fresh, truth_points):
    """``name`` and ``name+map``: the stage-3 lines, each with its fresh RMS (mm)."""
    factory = factory_of(name, pool(robot))
    result = calibrate_model(robot, train, FAST_SETTINGS, factory(robot, train))
    model, x = result.model, result.x
    inside = train.positions_m - model.positions(model_inputs(model, train), x)
    fitted = fit_residual_map(train.q, inside, seed, n_joints=train.q.shape[1])
    cv = step_cv_residuals(robot, train, factory, 5, seed, FAST_SETTINGS, PER_FOLD)
    lines = map_stage_lines(name, effective_parameters(result), fitted, train.q, cv)
    probe = Measurements.from_arrays(q_fresh, truth_points)
    predicted = model.positions(model_inputs(model, probe), x)
    mean, _ = fitted.predict(q_fresh)
    for line, correction in zip(lines, (0.0, mean), strict=True):
        error = predicted + correction - truth_points
        line["fresh_mm"] = float(np.sqrt(np.mean(np.sum(error**2, axis=1)))) * 1e3
    return lines


def run_cell(robot, kind, n, seed, fresh):
    train, q_fresh, truth_points = cell(robot, kind, n, seed, fresh)
    start = time.process_time()
    stages = choose(robot, train, "staged", seed, 1)["stages"]
    first, last = stages[0], stages[-1]
    lines = stage_lines(robot, train, last, seed, q_fresh, truth_points)
    if first != last:
        lines += stage_lines(robot, train, first, seed, q_fresh, truth_points)[1:]
    best = min(lines, key=lambda line: line["fresh_mm"])
    chosen = {"last": choose_map_stage(lines[:2]), "every": choose_map_stage(lines)}
    return {
        "cell": f"{robot.name} | {kind} | {n} | {seed}",
        "stages": " -> ".join(stages),
        "lines": lines,
        "chosen": chosen,
        "ratio": {v: line["fresh_mm"] / best["fresh_mm"] for v, line in chosen.items()},
        "best": best,
        "seconds": time.process_time() - start,
    }


def _row(out) -> str:
    figures = ", ".join(
        f"{line['name']} {line['cv_rms_mm']:.4f}±{line['cv_rms_se_mm']:.4f} "
        f"p {line['parameters']:.0f} fresh {line['fresh_mm']:.4f}"
        for line in out["lines"]
    )
    last, every = out["chosen"]["last"], out["chosen"]["every"]
    return (
        f"| {out['cell']} | {out['stages']} | {figures} | {last['name']} "
        f"({out['ratio']['last']:.3f}) | {every['name']} ({out['ratio']['every']:.3f}) | "
        f"{out['seconds']:.0f} |"
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robots", default="ur5,z1")
    p.add_argument("--rows", default="150,400")
    p.add_argument(
        "--truths", default="harmonic,compliant,smooth,harmonic+smooth,fractional,coupled"
    )
    p.add_argument("--seeds", default="0")
    p.add_argument("--fresh", type=int, default=500)
    a = p.parse_args()
    print(
        "| robot | truth | rows | seed | stages 1 -> 2 | stage-3 lines: CV RMS ± SE mm, "
        "effective parameters, fresh RMS mm | last chose (ratio) | every chose (ratio) | CPU s |"
    )
    outs = []
    for name in a.robots.split(","):
        robot = load_robot(name)
        for kind in a.truths.split(","):
            for n in (int(v) for v in a.rows.split(",")):
                for seed in (int(v) for v in a.seeds.split(",")):
                    outs.append(run_cell(robot, kind, n, seed, a.fresh))
                    print(_row(outs[-1]), flush=True)
    for variant in ("last", "every"):
        ratios = [out["ratio"][variant] for out in outs]
        print(f"{variant}: mean ratio {np.mean(ratios):.3f}, worst {max(ratios):.3f}")


if __name__ == "__main__":
    main()
