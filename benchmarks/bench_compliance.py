"""Joint compliance under payload: the rigid ``complete`` model against the compliant one.

    python benchmarks/bench_compliance.py [--seeds 10] [--poses 60] [--figure docs/images/compliance.png]
    python benchmarks/bench_compliance.py --plan [--seeds 10] [--poses 20]

The true robot: a factory-like UR5 (seed s) whose joints twist under gravity and the
payload: compliances 0, 1e-5, 2e-5, 1e-4, 1e-4, 1e-4 rad/Nm (shoulder 1e5 Nm/rad, elbow
5e4, wrists 1e4; joint 1 about the vertical), the torques from the example-robot-data
UR5's inertias. Each seed: 60 poses, each carrying a payload drawn from 0-5 kg, 0.02 mm
noise per axis; least squares (``lm``). Judged noise free on 300 fresh poses with fresh
payloads (0-5 kg): the RMS of |true − predicted| tool point, mm; and at the paper's
targets A and B, tool down, compensated while carrying 5 kg: |true − target|, mm.

The same on rigid truths (the same factory-like UR5s, compliances 0): the compliant
model must not overfit (compliances near 0, accuracy within 5 % of the rigid fit).

``--plan``: poses for compliance. The planner (:func:`study.planning.plan`) chooses the
poses for the compliant model, each of 1000 feasible candidates measurable carrying 0 or
5 kg, for the predicted error at A and B carrying 5 kg; against random poses carrying
0-5 kg (the study's way) and a plan whose candidates carry no payload. Per seed the poses
are measured on that compliant truth (0.02 mm noise) and calibrated; judged at A and B
compensated carrying 5 kg. Predicted: the plan's σ at A and B (RMS over seeds of
sqrt(trace C)); measured: the RMS over seeds of |true − target|.
"""

from __future__ import annotations

import argparse

import numpy as np

from study import load_robot
from study.calibration import CalibrationSettings, calibrate, calibrate_compliant, model_inputs
from study.compensation import compensate, tool_down_pose
from study.experiment import PAPER_TARGETS_MM
from study.measurements import Measurements
from study.models import CompliantModel, Parameterization
from study.planning import DesignSpace, GASettings, default_targets_q, plan
from study.simulation import MeasuringDevice, draw_payloads, make_truth

COMPLIANCE = np.array([0.0, 1e-5, 2e-5, 1e-4, 1e-4, 1e-4])
NOISE_M = 2e-5
HEAVY_KG = 5.0


def measure(robot, truth, poses, rng, noise_m=NOISE_M):
    q = robot.sample_configurations(poses, rng)
    payload = draw_payloads((0.0, 5.0), poses, rng)
    positions, _, _ = MeasuringDevice(noise_m=noise_m).measure(truth.tool_pose(q, payload), rng)
    return Measurements.from_arrays(q, positions, payload_kg=payload)


def judged(robot, truth, result, held):
    """Held-out RMS mm (noise free) and the errors at A and B carrying 5 kg, mm."""
    predicted = result.model.positions(model_inputs(result.model, held), result.x)
    rms = float(np.sqrt(np.mean(np.sum((predicted - held.positions_m) ** 2, axis=1)))) * 1e3
    return [rms, *at_targets(robot, truth, result)]


def at_targets(robot, truth, result):
    """|true − target| at A and B, compensated carrying 5 kg, mm."""
    at = []
    for xyz in PAPER_TARGETS_MM.values():
        target = tool_down_pose(np.array(xyz) * 1e-3)
        q = compensate(robot, result.model, result.x, target, "ik", payload_kg=HEAVY_KG)
        at.append(float(np.linalg.norm(truth.tool_position(q, HEAVY_KG) - target[:3, 3])) * 1e3)
    return at


def run_seed(robot, seed, poses, compliance):
    truth = make_truth(robot, f"factory-like:seed={seed}", np.random.default_rng(seed))
    truth = truth.with_compliance(compliance)
    rng = np.random.default_rng(1000 + seed)
    measurements = measure(robot, truth, poses, rng)
    held = measure(robot, truth, 300, rng, noise_m=0.0)
    settings = CalibrationSettings(method="lm", seed=seed)
    base = Parameterization(robot, "complete")
    rigid = calibrate(robot, measurements, settings, model=base, progress=False)
    compliant = calibrate_compliant(robot, measurements, settings, CompliantModel(base), False)
    c = compliant.model.compliance(compliant.x)
    return judged(robot, truth, rigid, held), judged(robot, truth, compliant, held), c


def table(rows, label):
    rows = np.array(rows)
    mean = rows.mean(axis=0)
    print(f"| {label} | {mean[0]:.4f} | {rows[:, 0].max():.4f} | {mean[1]:.4f} | {mean[2]:.4f} |")
    return mean


def figure(path, results):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    labels = ["held-out RMS", "A, 5 kg", "B, 5 kg"]
    width = 0.2
    for k, (name, rows) in enumerate(results.items()):
        ax.bar(np.arange(3) + (k - 1.5) * width, np.mean(rows, axis=0), width, label=name)
    ax.set_xticks(np.arange(3), labels)
    ax.set_yscale("log")
    ax.set_ylabel("error, mm (mean of seeds)")
    ax.legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.1))
    fig.tight_layout()
    fig.savefig(path, dpi=120, metadata={"Software": None})


PLAN_GA = GASettings(population=16, accuracy_generations=10, front_generations=5)
PLANS = ("planned, 0 or 5 kg", "planned, 0 kg only", "random, 0-5 kg")


def poses_of(robot, model, name, seed, poses):
    """The poses (N, 7) of one design and its predicted σ at A and B carrying 5 kg, mm."""
    rng = np.random.default_rng([seed, 5])
    if name.startswith("random"):
        q = model.inputs(
            robot.sample_configurations(poses, rng), draw_payloads((0.0, HEAVY_KG), poses, rng)
        )
        targets = model.inputs(default_targets_q(robot), HEAVY_KG)
        sigma = DesignSpace(model, q, targets, NOISE_M).criteria(np.arange(poses))["sigma_mm"]
        return q, sigma
    masses = (0.0, HEAVY_KG) if "5 kg" in name else (0.0,)
    designed = plan(
        robot, poses, model=model, candidates=1000, seed=seed, ga=PLAN_GA,
        payloads_kg=masses, target_payload_kg=HEAVY_KG,
    )  # fmt: skip
    return designed.q, list(designed.methods["ga"]["sigma_mm"].values())


def plan_seed(robot, seed, poses):
    """Per design: (predicted σ at A, B; measured error at A, B), mm, on one compliant truth."""
    truth = make_truth(robot, f"factory-like:seed={seed}", np.random.default_rng(seed))
    truth = truth.with_compliance(COMPLIANCE)
    model = CompliantModel(Parameterization(robot, "complete"))
    out = {}
    for name in PLANS:
        q, sigma = poses_of(robot, model, name, seed, poses)
        rng = np.random.default_rng([seed, 6])
        positions, _, _ = MeasuringDevice(noise_m=NOISE_M).measure(
            truth.tool_pose(q[:, :6], q[:, 6]), rng
        )
        data = Measurements.from_arrays(q[:, :6], positions, payload_kg=q[:, 6])
        settings = CalibrationSettings(method="lm", seed=seed)
        result = calibrate_compliant(robot, data, settings, model, False)
        out[name] = [*sigma, *at_targets(robot, truth, result)]
    return out


def plan_table(seeds, poses):
    robot, rows = load_robot("ur5"), {name: [] for name in PLANS}
    for seed in range(seeds):
        for name, values in plan_seed(robot, seed, poses).items():
            rows[name].append(values)
    print(f"{seeds} seeds, {poses} poses, compliant model; at A and B carrying {HEAVY_KG:g} kg\n")
    print("| poses | predicted A, mm | predicted B, mm | measured A, mm | measured B, mm |")
    print("|---|---|---|---|---|")
    for name, values in rows.items():
        rms = np.sqrt(np.mean(np.square(values), axis=0))
        print(f"| {name} | " + " | ".join(f"{v:.4f}" for v in rms) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--poses", type=int, default=None, help="default 60 (20 with --plan)")
    parser.add_argument("--figure", help="write the bar chart here (PNG)")
    parser.add_argument("--plan", action="store_true", help="planned vs random poses")
    args = parser.parse_args()
    if args.plan:
        plan_table(args.seeds, args.poses or 20)
        return
    args.poses = args.poses or 60
    robot = load_robot("ur5")
    results = {k: [] for k in ("compliant truth, rigid fit", "compliant truth, compliant fit")}
    results |= {k: [] for k in ("rigid truth, rigid fit", "rigid truth, compliant fit")}
    fitted_on_rigid = []
    names = list(results)
    for seed in range(args.seeds):
        rigid, compliant, _ = run_seed(robot, seed, args.poses, COMPLIANCE)
        results[names[0]].append(rigid)
        results[names[1]].append(compliant)
        rigid, compliant, c = run_seed(robot, seed, args.poses, np.zeros(6))
        results[names[2]].append(rigid)
        results[names[3]].append(compliant)
        fitted_on_rigid.append(c)
    print(f"{args.seeds} seeds, {args.poses} poses, payloads 0-5 kg, noise 0.02 mm per axis\n")
    print("| case | held-out RMS, mm | worst seed, mm | A with 5 kg, mm | B with 5 kg, mm |")
    print("|---|---|---|---|---|")
    means = {name: table(rows, name) for name, rows in results.items()}
    ratio = means[names[3]][0] / means[names[2]][0]
    print(f"\nrigid truths: compliant fit / rigid fit held-out RMS = {ratio:.3f}")
    largest = np.max(np.array(fitted_on_rigid), axis=0)
    print(
        "rigid truths: largest fitted compliance per joint, rad/Nm: "
        + ", ".join(f"{v:.2g}" for v in largest)
    )
    if args.figure:
        figure(args.figure, results)


if __name__ == "__main__":
    main()
