"""Can a rule tell compliance from geometry on the TIAGo's 37 training postures? Simulated cells.

    python benchmarks/bench_tiago_choice.py [--seeds 4] [--rules staged,aicc,gcv] [--extra 0]

Why: under the one rule (``staged``) the real TIAGo lands behind FIGAROH on its validation
session (3.51 against 3.07 mm) while AICc, which keeps the arm's compliance, lands ahead
(2.83); AICc was the chain family's default, chosen after that file was read. Here the
truth is known, so a rule can be judged without a held-out file.

A cell: the training file's 37 joint configurations (``figaroh_tiago_mocap_training``;
the validation file is not read), its mocap noise (1.4 mm per axis, the training fit's
device-noise estimate, rounded), unknown frame and marker, and one of two truths, each
fitted by least squares on the training rows themselves: ``complete+compliance`` (the
arm twists under its own weight) and ``complete`` (rigid). Each ``--seeds`` value draws
the noise. Each rule chooses on the noisy rows with the CLI's 3 fold assignments
(``staged``: the default ``--model auto``; ``staged:R``: its stages with rule R inside
each; the others single-stage ``--model-choice`` rules); every candidate any rule's table names is fitted (LM) and judged, noise-free, on
the configurations of 12000 seeded draws that fall in the training joint ranges ± 0.05
rad (111 of them; FIGAROH's "new" posture group). A rule's score in a cell: the fresh RMS of its choice over the best
candidate's (1 = it chose the best among those the rules named: compare ratios within
one run). Printed: one line per cell, then per rule and truth the mean fresh RMS (the
same in any run), the mean ratio and how often it kept compliance. ``--extra N`` adds N simulated postures,
drawn as the fresh ones (another seed), to the 37: how many would tell the truths apart.
"""

from __future__ import annotations

import argparse

import numpy as np
from bench_choice import factory_of  # a candidate's name -> its factory (+harmonicsK)

from study import load_robot
from study.calibration import (
    CalibrationSettings,
    calibrate_model,
    choose_model,
    model_for,
    model_inputs,
)
from study.calibration._auto import staged_choice
from study.errors import IdentificationError
from study.measurements import Measurements, read_measurements
from study.models import model_family
from study.resources import data_dir

TRAINING = "figaroh_tiago_mocap_training_2021-11-30.csv"
NOISE_M = 1.4e-3
TRUTHS = ("complete+compliance", "complete")
FRAMES = ("unknown", "unknown")  # the measurement frame and the marker, as on the real file
LM = CalibrationSettings(method="lm", loss="linear")


def _fit(robot, pool, name, rows):
    result = calibrate_model(robot, rows, LM, factory_of(name, pool)(robot, rows))
    return result.model, result.x


def _points(model, x, q):
    return model.positions(model_inputs(model, Measurements.from_arrays(q, q[:, :3])), x)


def configurations_inside(robot, q_train: np.ndarray, seed: int, count: int | None = None):
    """Seeded joint samples inside the training ranges ± 0.05 rad.

    Those of one batch of 12000 draws (``count`` None), or the first ``count`` of as
    many batches as it takes.
    """
    rng, low, high = np.random.default_rng(seed), q_train.min(0) - 0.05, q_train.max(0) + 0.05
    found: list[np.ndarray] = []
    while not found or (count is not None and sum(map(len, found)) < count):
        q = robot.sample_configurations(12000, rng)
        found.append(q[np.all((q >= low) & (q <= high), axis=1)])
    return np.vstack(found)[:count]


def _choose(robot, rows, rule: str) -> dict:
    """The choice of ``rule`` (``staged:R``: the one rule's stages, R within each)."""
    if rule.startswith("staged:"):
        candidates = model_family(robot).candidates(robot, *FRAMES)
        options = {"k": 5, "seed": 0, "rule": rule.partition(":")[2], "repeats": 3}
        return staged_choice(robot, rows, candidates, choose_model, **options)
    options = {} if rule == "staged" else {"rule": rule}
    return model_for(robot, rows, "auto", *FRAMES, seed=0, repeats=3, **options)[1]


def run_cell(robot, pool, truth, q, q_fresh, seed, rules):
    """One line per cell: each rule's choice, its fresh RMS (mm) and the best candidate's."""
    model, x = truth
    points, fresh = _points(model, x, q), _points(model, x, q_fresh)
    noisy = points + np.random.default_rng(seed).normal(0, NOISE_M, points.shape)
    rows = Measurements.from_arrays(q, noisy, source="<simulated TIAGo>")
    chosen, names = {}, set()
    for rule in rules:
        choice = _choose(robot, rows, rule)
        chosen[rule] = choice["chosen"]
        names |= {row["name"] for row in choice["table"]}
    scores = {}
    for name in sorted(names):
        try:
            fitted, xf = _fit(robot, pool, name, rows)
        except IdentificationError:  # a candidate the rows cannot fit (harmonics): unrated
            scores[name] = np.inf
            continue
        error = _points(fitted, xf, q_fresh) - fresh
        scores[name] = float(np.sqrt(np.mean(np.sum(error**2, axis=1)))) * 1e3
    best = min(scores, key=scores.__getitem__)
    return chosen, {rule: scores[chosen[rule]] / scores[best] for rule in rules}, scores, best


def main() -> int:
    """Print the table; exit 0 (skipping, with a message, when the training file is absent)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=4)
    p.add_argument("--rules", default="staged,aicc,gcv")
    p.add_argument("--extra", type=int, default=0)
    a = p.parse_args()
    folder = data_dir()
    if folder is None or not (folder / TRAINING).is_file():
        print(f"skipped: {TRAINING} not found (set $STUDY_SHARED_DATA to the shared data folder)")
        return 0
    robot, rules = load_robot("tiago"), a.rules.split(",")
    training = read_measurements(
        folder / TRAINING, mapping="figaroh_tiago", robot=robot, frame="device"
    )
    pool = model_family(robot).candidates(robot, *FRAMES)
    q_fresh = configurations_inside(robot, training.q, 99)
    q = training.q
    if a.extra:
        q = np.vstack([q, configurations_inside(robot, training.q, 7, a.extra)])
    print(f"{len(q)} training postures ({a.extra} simulated), {len(q_fresh)} fresh ones")
    print("| truth | seed | " + " | ".join(rules) + " | best (fresh RMS mm) |")
    summary: dict[tuple[str, str], list[tuple[float, float, bool]]] = {}
    for truth_name in TRUTHS:
        truth = _fit(robot, pool, truth_name, training)
        for seed in range(a.seeds):
            chosen, ratio, scores, best = run_cell(robot, pool, truth, q, q_fresh, seed, rules)
            cells = " | ".join(
                f"{chosen[r]} ({scores[chosen[r]]:.2f}, {ratio[r]:.2f})" for r in rules
            )
            print(f"| {truth_name} | {seed} | {cells} | {best} ({scores[best]:.2f}) |", flush=True)
            for r in rules:
                line = (ratio[r], scores[chosen[r]], "compliance" in chosen[r])
                summary.setdefault((r, truth_name), []).append(line)
    for (rule, truth_name), lines in summary.items():
        ratios, fresh, kept = zip(*lines, strict=True)
        print(
            f"{rule} on {truth_name} truths: mean fresh RMS {np.mean(fresh):.3f} mm, "
            f"mean ratio {np.mean(ratios):.3f}, compliance kept in {sum(kept)} of {len(kept)}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
