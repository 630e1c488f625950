"""Which rule should ``--model auto`` use? Simulated cells whose truth is known.

    python benchmarks/bench_choice.py [--robots ur5,z1] [--rows 50,150,300] [--seeds 0]
        [--truths geometric,harmonic,compliant,compliant:0.1] [--rules staged,exact]
        [--fresh 500] [--repeats 1]

A cell: a robot (the UR5, a D-H arm, known frame and tool; the Z1, a serial arm), a
truth, N training rows (uniform joint samples, 0.02 mm noise per axis) and a seed. The
truths (every one the complete model with 0.2 mm / 0.2 mrad link errors, seeded):

- ``geometric``: nothing else (the rule must choose no compliance, harmonics or map);
- ``harmonic``: plus K = 2 harmonics of joints 1-5 (0.5 mrad each, as in
  tests/models/test_harmonic.py);
- ``compliant``: plus compliances (0, 1, 1, 2, 2, 0) × 1e-5 rad/Nm under gravity;
  ``compliant:S``: the same scaled by S (the rule must choose compliance where the
  twist the geometry cannot absorb is above the noise floor: the line's ``rigid/floor``
  column, the per-axis RMS that the complete rigid model leaves on the noise-free
  training points, over the floor σ·√(p/3n) of that fit's p parameters on n rows).

Each rule runs ``--model auto``'s choice on the training rows with ``--repeats`` fold
assignments: ``staged`` (the default, :func:`study.calibration.model_for`: one-SE on
one-step folds at each stage), ``exact`` (the same stages, one-SE on refitted folds:
:func:`study.calibration._auto.staged_choice` with ``rule="one_se"``), ``staged:R`` (the
same stages, rule R within each: ``staged:gcv``), or any
``--model-choice`` value (``aicc``, ``one_se``, ``one_se_step``: one choice among the
family's candidates, the geometric ones and, where the links have inertias, their
``+compliance``; ``one_se_step`` is the D-H family's default). Every candidate either
rule's table names is then fitted on the training rows and judged on ``--fresh`` new
poses against the truth (no noise): the score of a rule in a cell is the fresh-row RMS of
what it chose over the best candidate's (1 = it chose the best). Printed: one line per
cell and rule, then per rule the mean and worst ratio and the non-geometric terms chosen
on geometric truths, and the confusion table of compliance (truth with or without it,
chosen with or without it).
"""

from __future__ import annotations

import argparse
import re
import time

import numpy as np

from study import load_robot
from study.calibration import FAST_SETTINGS, calibrate_model, choose_model, model_for, model_inputs
from study.calibration._auto import harmonic_factory, staged_choice
from study.measurements import Measurements
from study.models import CompliantModel, HarmonicModel, build_model, model_family, serial_model

NOISE_M = 2e-5
COMPLIANCE = np.array([0.0, 1.0, 1.0, 2.0, 2.0, 0.0]) * 1e-5


def _geometric_truth(robot, rows):
    if robot.dh is None:  # no six-row D-H table: the chain family's complete model
        return serial_model(robot, rows, "complete", "known", "known")
    return build_model(robot, rows, "complete")


def truth_of(robot, kind: str, seed: int, rows):
    """(model, x) of the truth ``kind`` on ``robot`` (``compliant:S``: compliances × S)."""
    rng = np.random.default_rng(1000 + seed)
    base = _geometric_truth(robot, rows)
    xb = rng.normal(0, 2e-4, base.n)
    if kind == "geometric":
        return base, xb
    if kind == "harmonic":
        model = HarmonicModel(base, 2)
        amplitudes = rng.normal(0, 5e-4, (model.n_joints, 4))
        amplitudes[5:] = 0.0  # joint 6 turns the tool point about itself
        return model, np.r_[xb, amplitudes.ravel()]
    scale = float(kind.partition(":")[2] or 1.0)
    model = CompliantModel(base, robot.spec.payload_com_in_tool_m)
    return model, np.r_[xb, scale * COMPLIANCE[: model.n_joints]]


def _points(model, x, q):
    return model.positions(model_inputs(model, Measurements.from_arrays(q, q[:, :3])), x)


def cell_data(robot, kind, n, seed, fresh):
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(n + fresh, rng)
    probe = Measurements.from_arrays(q[:n], np.zeros((n, 3)), source="probe")
    model, x = truth_of(robot, kind, seed, probe)
    points = _points(model, x, q)
    noisy = points[:n] + rng.normal(0, NOISE_M, (n, 3))
    train = Measurements.from_arrays(q[:n], noisy, source=f"<{kind} truth>")
    exact = Measurements.from_arrays(q[:n], points[:n], source=f"<{kind} truth, no noise>")
    return train, exact, q[n:], points[n:]


def rigid_leftover_floors(robot, exact):
    """Per-axis RMS the complete rigid model leaves on noise-free rows, over σ·√(p/3n)."""
    model = _geometric_truth(robot, exact)
    result = calibrate_model(robot, exact, FAST_SETTINGS, model)
    residual = result.model.positions(model_inputs(result.model, exact), result.x)
    floor = NOISE_M * np.sqrt(int(result.identified.sum()) / (3 * len(exact)))
    return float(np.sqrt(np.mean((residual - exact.positions_m) ** 2))) / floor


def pool(robot):
    """name -> factory of the family's candidates, known frame and tool (and +compliance)."""
    return model_family(robot).candidates(robot, "known", "known")


def factory_of(name, candidates):
    match = re.fullmatch(r"(.*)\+harmonics(\d+)", name)
    if match:
        return harmonic_factory(candidates[match[1]], int(match[2]))
    return candidates[name]


def fresh_rms_mm(robot, train, factory, q, truth_points):
    model, x = factory(robot, train), np.zeros(0)
    if model.n:
        result = calibrate_model(robot, train, FAST_SETTINGS, model)
        model, x = result.model, result.x
    probe = Measurements.from_arrays(q, truth_points)
    predicted = model.positions(model_inputs(model, probe), x)
    return float(np.sqrt(np.mean(np.sum((predicted - truth_points) ** 2, axis=1)))) * 1e3


def choose(robot, train, rule, seed, repeats):
    """The choice of ``rule`` on the training rows.

    ``exact``: the stages with one-SE on refitted folds; ``staged:R``: with rule R.
    """
    if rule == "exact" or rule.startswith("staged:"):  # the stages, R within each
        inner = "one_se" if rule == "exact" else rule.partition(":")[2]
        options = {"k": 5, "seed": seed, "rule": inner, "repeats": repeats}
        return staged_choice(robot, train, pool(robot), choose_model, **options)
    return model_for(robot, train, "auto", seed=seed, repeats=repeats, rule=rule)[1]


def run_cell(robot, kind, n, seed, rules, fresh, repeats=1):
    train, exact, q, truth_points = cell_data(robot, kind, n, seed, fresh)
    leftover = rigid_leftover_floors(robot, exact) if kind.startswith("compliant") else 0.0
    chosen, seconds = {}, {}
    for rule in rules:
        start = time.process_time()
        choice = choose(robot, train, rule, seed, repeats)
        chosen[rule], seconds[rule] = choice["chosen"], time.process_time() - start
        names = [row["name"] for row in choice["table"]]
        chosen.setdefault("_names", set()).update(names)
    candidates = pool(robot)
    scores = {
        name: fresh_rms_mm(robot, train, factory_of(name, candidates), q, truth_points)
        for name in sorted(chosen.pop("_names"))
    }
    best = min(scores, key=scores.get)
    return [
        {
            "robot": robot.name,
            "truth": kind,
            "rows": n,
            "seed": seed,
            "rule": rule,
            "chosen": chosen[rule],
            "fresh_mm": scores[chosen[rule]],
            "best": best,
            "best_mm": scores[best],
            "ratio": scores[chosen[rule]] / scores[best],
            "seconds": seconds[rule],
            "rigid_floors": leftover,
        }
        for rule in rules
    ]


def _confusion(lines) -> str:
    """Compliance chosen / not, by truth: compliant above or below the floor, rigid ones."""
    classes = {}
    for line in lines:
        if line["truth"].startswith("compliant"):
            truth = "compliant above floor" if line["rigid_floors"] > 1 else "compliant below floor"
        else:
            truth = f"{line['truth']} (rigid)"
        counts = classes.setdefault(truth, [0, 0])
        counts["compliance" not in line["chosen"]] += 1
    return ", ".join(f"{truth} {yes} / {no}" for truth, (yes, no) in classes.items())


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robots", default="ur5,z1")
    p.add_argument("--truths", default="geometric,harmonic,compliant")
    p.add_argument("--rows", default="50,150,300")
    p.add_argument("--seeds", default="0")
    p.add_argument("--rules", default="staged,exact")
    p.add_argument("--fresh", type=int, default=500)
    p.add_argument("--repeats", type=int, default=1)
    a = p.parse_args()
    rules = a.rules.split(",")
    lines = []
    print(
        "| robot | truth | rows | seed | rule | chose | fresh mm | best | best mm | ratio | CPU s | rigid/floor |"
    )
    for name in a.robots.split(","):
        robot = load_robot(name)
        for kind in a.truths.split(","):
            for n in (int(v) for v in a.rows.split(",")):
                for seed in (int(v) for v in a.seeds.split(",")):
                    for line in run_cell(robot, kind, n, seed, rules, a.fresh, a.repeats):
                        lines.append(line)
                        print(
                            "| {robot} | {truth} | {rows} | {seed} | {rule} | {chosen} | "
                            "{fresh_mm:.4f} | {best} | {best_mm:.4f} | {ratio:.3f} | "
                            "{seconds:.1f} | {rigid_floors:.2f} |".format(**line),
                            flush=True,
                        )
    for rule in rules:
        mine = [line for line in lines if line["rule"] == rule]
        print(f"{rule}: compliance chosen / not chosen, by truth: " + _confusion(mine))
        ratios = [line["ratio"] for line in mine]
        wrong = [
            line["chosen"]
            for line in mine
            if line["truth"] == "geometric" and re.search(r"compliance|harmonics", line["chosen"])
        ]
        print(
            f"{rule}: mean ratio {np.mean(ratios):.3f}, worst {max(ratios):.3f}, "
            f"non-geometric terms chosen on geometric truths: {wrong or 'none'}"
        )


if __name__ == "__main__":
    main()
