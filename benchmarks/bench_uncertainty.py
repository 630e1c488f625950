"""Is the predicted uncertainty calibrated? E[|e|²/σ²] on held-out points, over noise seeds.

    python benchmarks/bench_uncertainty.py [--seeds 20] [--loss linear] [--planned-candidates 5000]

The true robot is ``factory-like:seed=1`` (a UR5 drawn with real UR5s' link errors), the
model ``complete``, the noise 0.02 mm per axis. For each noise seed, the cell measures N
poses and calibrates (least squares, ``--loss``); at held-out poses, e = P̂ − P_true (the
calibrated model's position minus the true one, no measurement noise) is compared with
the predicted covariance Σ = J·C·Jᵀ of :func:`study.calibration.point_covariance`
(C the fit's parameter covariance, with its estimated noise):

- E[|e|²/σ²], σ² = trace Σ: 1 if σ is right (the mean over points and seeds);
- the fraction of points within the "2σ" ellipsoid eᵀΣ⁻¹e ≤ χ²₃(0.9545) = 8.03
  (3-D: the chi-square with 3 dof; 0.9545 if the errors are Gaussian with covariance Σ);
- the fraction with |e| ≤ 2σ (a looser, scalar reading).

σ comes from the fit's estimated noise, with ν = 3N − p degrees of freedom (p = 25
identified): then E[|e|²/σ²] = ν/(ν − 2) (1.016 at 50 poses, 1.111 at 15) and the 2σ
fraction is F(3, ν) at 8.03/3 (0.950 at 50 poses, 0.925 at 15), which the lines print.

Two designs: 50 random feasible poses (drawn afresh per seed), and the 15 poses
``study plan --poses 15`` chooses (fixed; only the noise changes). Held-out points:
500 feasible poses (the workspace) and the targets A and B (tool down).
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.stats import chi2
from scipy.stats import f as f_dist

from study import load_robot
from study.calibration import CalibrationSettings, calibrate, point_covariance
from study.kinematics import sample_feasible
from study.measurements import Measurements
from study.models import Parameterization
from study.planning import default_targets_q, plan
from study.simulation import MeasuringDevice, make_truth

NOISE_M = 2e-5
TWO_SIGMA = chi2.cdf(4.0, 1)  # 0.9545: the 1-D ±2σ probability


def one_seed(robot, model, truth, q, held_sets, seed, loss):
    """Per held-out set: (|e|²/σ², eᵀΣ⁻¹e) per point, after one calibration; and its noise."""
    positions, _, _ = MeasuringDevice(noise_m=NOISE_M).measure(
        truth.tool_pose(q), np.random.default_rng(seed)
    )
    settings = CalibrationSettings(method="lm", loss=loss)
    result = calibrate(robot, Measurements.from_arrays(q, positions), settings, model, False)
    out = {}
    for name, held in held_sets.items():
        error = model.positions(held, result.x) - truth.tool_position(held)
        sigma2 = point_covariance(model, result.x, result.covariance, held)
        trace = np.trace(sigma2, axis1=1, axis2=2)
        inverse = np.linalg.pinv(sigma2, hermitian=True)
        out[name] = (
            np.sum(error**2, axis=1) / trace,
            np.einsum("ni,nij,nj->n", error, inverse, error),
        )
    return out, (result.noise_mm, 3 * len(q) - int(result.identified.sum()))


def summary(label, ratios, mahalanobis, noise):
    """One line: E[|e|²/σ²] (with its spread over seeds), the 2σ fractions, the noise estimate.

    With σ from the fit's estimated noise (ν = 3N − p degrees of freedom), E[|e|²/σ²] is
    ν/(ν − 2), not 1, and eᵀΣ⁻¹e/3 follows F(3, ν): the "expect" figures say so.
    """
    per_seed = np.array([r.mean() for r in ratios])
    r, m = np.concatenate(ratios), np.concatenate(mahalanobis)
    dof = noise[0][1]
    inside = np.mean(m <= chi2.ppf(TWO_SIGMA, 3))
    expected_inside = f_dist.cdf(chi2.ppf(TWO_SIGMA, 3) / 3, 3, dof)
    print(
        f"{label:<34} E[|e|²/σ²] {r.mean():.3f} (expect {dof / (dof - 2):.3f} for ν = {dof}; "
        f"seeds: median {np.median(per_seed):.3f}, 5-95% {np.percentile(per_seed, 5):.2f}-"
        f"{np.percentile(per_seed, 95):.2f}); in 2σ ellipsoid {inside:.3f} (expect "
        f"{expected_inside:.3f}; {TWO_SIGMA:.3f} with σ known); |e|≤2σ {np.mean(r <= 4.0):.3f}; "
        f"noise est. {np.mean([n for n, _ in noise]) * 1e3:.1f} µm"
    )


def run(robot, model, truth, design, held_sets, seeds, loss):
    """Collect the per-seed figures of one design (a function of the seed giving q)."""
    out = {name: ([], [], []) for name in held_sets}
    for seed in range(seeds):
        figures, noise = one_seed(robot, model, truth, design(seed), held_sets, 1000 + seed, loss)
        for name, (r, m) in figures.items():
            for bucket, value in zip(out[name], (r, m, noise), strict=True):
                bucket.append(value)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--loss", default="linear", choices=("linear", "soft_l1"))
    parser.add_argument("--planned-candidates", type=int, default=5000)
    args = parser.parse_args()
    robot = load_robot("ur5")
    model = Parameterization(robot, "complete")
    truth = make_truth(robot, "factory-like:seed=1", np.random.default_rng(0))
    held_sets = {
        "workspace (500 feasible)": sample_feasible(robot, 500, np.random.default_rng(99)),
        "targets A, B": default_targets_q(robot),
    }
    planned = plan(robot, 15, candidates=args.planned_candidates, seed=0).q
    designs = {
        "50 random feasible": lambda seed: sample_feasible(
            robot, 50, np.random.default_rng([7, seed])
        ),
        "15 planned (study plan --poses 15)": lambda seed: planned,
    }
    print(f"{args.seeds} noise seeds, noise {NOISE_M * 1e3} mm, complete model, loss {args.loss}")
    for label, design in designs.items():
        results = run(robot, model, truth, design, held_sets, args.seeds, args.loss)
        for name, (ratios, mahalanobis, noise) in results.items():
            summary(f"{label}, at {name}", ratios, mahalanobis, noise)


if __name__ == "__main__":
    main()
