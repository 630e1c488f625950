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

Two designs: 50 random feasible poses (drawn afresh per seed), and the 15 poses
``study plan --poses 15`` chooses (fixed; only the noise changes). Held-out points:
500 feasible poses (the workspace) and the targets A and B (tool down).
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.stats import chi2

from study import load_robot
from study.calibration import CalibrationSettings, calibrate, point_covariance
from study.kinematics import sample_feasible
from study.measurements import Measurements
from study.models import Parameterization
from study.planning import default_targets_q, plan
from study.simulation import MeasuringDevice, make_truth

NOISE_M = 2e-5
TWO_SIGMA = chi2.cdf(4.0, 1)  # 0.9545: the 1-D ±2σ probability


def one_seed(robot, model, truth, q, held, seed, loss):
    """Per held-out point: |e|²/σ², eᵀΣ⁻¹e and |e|/σ, for one noise seed."""
    positions, _, _ = MeasuringDevice(noise_m=NOISE_M).measure(
        truth.tool_pose(q), np.random.default_rng(seed)
    )
    settings = CalibrationSettings(method="lm", loss=loss)
    result = calibrate(robot, Measurements.from_arrays(q, positions), settings, model, False)
    error = model.positions(held, result.x) - truth.tool_position(held)
    sigma2 = point_covariance(model, result.x, result.covariance, held)
    trace = np.trace(sigma2, axis1=1, axis2=2)
    mahalanobis = np.einsum("ni,nij,nj->n", error, np.linalg.pinv(sigma2, hermitian=True), error)
    return np.sum(error**2, axis=1) / trace, mahalanobis, result.noise_mm


def summary(label, ratios, mahalanobis, noise):
    """One line: E[|e|²/σ²] (with its spread over seeds), the 2σ fractions, the noise estimate."""
    per_seed = np.array([r.mean() for r in ratios])
    r, m = np.concatenate(ratios), np.concatenate(mahalanobis)
    inside = np.mean(m <= chi2.ppf(TWO_SIGMA, 3))
    scalar = np.mean(r <= 4.0)
    print(
        f"{label:<34} E[|e|²/σ²] {r.mean():.3f} (seeds: median {np.median(per_seed):.3f}, "
        f"5-95% {np.percentile(per_seed, 5):.2f}-{np.percentile(per_seed, 95):.2f}); "
        f"in 2σ ellipsoid {inside:.3f} (expect {TWO_SIGMA:.3f}); |e|≤2σ {scalar:.3f}; "
        f"noise est. {np.mean(noise) * 1e3:.1f} µm"
    )


def run(robot, model, truth, design, held_sets, seeds, loss):
    """Collect the per-seed figures of one design (a function of the seed giving q)."""
    out = {name: ([], [], []) for name in held_sets}
    for seed in range(seeds):
        q = design(seed)
        for name, held in held_sets.items():
            r, m, noise = one_seed(robot, model, truth, q, held, 1000 + seed, loss)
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
