"""The default robust loss against plain least squares and a robust reference.

    python benchmarks/bench_robust.py [--seeds 6] [--poses 50]

The complete model, 50 poses, 0.02 mm noise per axis, least squares only (``lm``). The
error is judged on 500 fresh configurations, noise free: the RMS of |true − predicted|
tool point, mm ("held-out RMS"). Two figures:

- **clean data**: the default loss (``soft_l1``: robust outlier search, then a plain
  refit of the rows kept) against ``loss = "linear"`` on the same data, over the seeds,
  on factory-like truths (no data files needed) and on the real UR5 factory
  calibrations where ``$STUDY_SHARED_DATA`` has them. Target: mean ratio within 2%.
- **5% outliers of 5 mm**: the default against plain least squares and against the
  robust reference of ``shared/notes/methods.md`` (SciPy's ``least_squares`` with
  ``soft_l1`` at the MAD scale, rows beyond 5σ dropped, plain refit), written here on
  SciPy so that it is independent of the package's solver. Target: within 10%.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy.optimize import least_squares

from study import load_robot
from study.calibration import CalibrationSettings, calibrate
from study.measurements import Measurements
from study.models import build_model
from study.resources import data_dir
from study.simulation import MeasuringDevice, make_truth

NOISE_M = 2e-5
OUTLIER_M = 5e-3
FACTORY = {
    "factory:tungkw": "ur_real_calibration_ur5_tungkw.yaml",
    "factory:foodbanana": "ur_real_calibration_ur5_foodbanana.yaml",
    "factory:calibconf": "ur_real_calibration_ur5_calibconf_issue179.yaml",
}


def truths() -> list[str]:
    """Factory-like truths always; the real UR5 calibrations where the data are."""
    folder = data_dir()
    real = [spec for spec, name in FACTORY.items() if folder and (folder / name).is_file()]
    return ["factory-like", *real]


def reference_fit(model, q, measured, index, sigma) -> np.ndarray:
    """soft_l1 at the MAD scale (SciPy), drop rows beyond 5σ·√3, plain refit: x (n,)."""
    at = model.at(q)

    def solve(rows, x0, **kw):
        def residual(xr):
            x = np.zeros(model.n)
            x[index] = xr
            return (at.positions(x)[rows] - measured[rows]).ravel()

        def jacobian(xr):
            x = np.zeros(model.n)
            x[index] = xr
            return at.jacobians(x)[rows][:, :, index].reshape(-1, len(index))

        return least_squares(
            residual, x0, jac=jacobian, x_scale=sigma[index], method="lm" if not kw else "trf", **kw
        ).x

    every = np.arange(len(q))
    xr = solve(every, np.zeros(len(index)))
    x = np.zeros(model.n)
    x[index] = xr
    scale = 1.4826 * np.median(np.abs(at.positions(x) - measured))
    xr = solve(every, xr, loss="soft_l1", f_scale=scale)
    x[index] = xr
    residual = at.positions(x) - measured
    scale = 1.4826 * np.median(np.abs(residual))
    keep = np.linalg.norm(residual, axis=1) <= 5 * scale * math.sqrt(3)
    x[index] = solve(np.flatnonzero(keep), xr)
    return x


def one_cell(robot, spec: str, seed: int, poses: int) -> dict[str, float]:
    """The held-out RMS (mm) of each fit on one truth and seed, clean and with outliers."""
    rng = np.random.default_rng(seed)
    truth = make_truth(robot, spec, rng)
    q = robot.sample_configurations(poses, rng)
    fresh = robot.sample_configurations(500, np.random.default_rng(10_000 + seed))
    expected = truth.tool_position(fresh)

    def held_out(model, x):
        error = model.positions(fresh, x) - expected
        return math.sqrt(np.mean(np.sum(error**2, axis=1))) * 1e3

    out = {}
    default, linear = CalibrationSettings(method="lm"), CalibrationSettings("lm", loss="linear")
    clean, _, _ = MeasuringDevice(noise_m=NOISE_M).measure(truth.tool_pose(q), rng)
    bad, _, _ = MeasuringDevice(
        noise_m=NOISE_M, outlier_fraction=0.05, outlier_m=OUTLIER_M
    ).measure(truth.tool_pose(q), np.random.default_rng(seed + 77))
    for label, positions in (("clean", clean), ("outliers", bad)):
        data = Measurements.from_arrays(q, positions)
        model = build_model(robot, data, "complete")
        fits = {
            name: calibrate(robot, data, settings, model=model, progress=False)
            for name, settings in (("default", default), ("linear", linear))
        }
        for name, result in fits.items():
            out[f"{label} {name}"] = held_out(model, result.x)
        if label == "outliers":
            index = fits["default"].identifiability.identifiable
            sigma = model.prior_sigma(1e-3, math.radians(0.1))
            out["outliers reference"] = held_out(
                model, reference_fit(model, q, positions, index, sigma)
            )
    return out


def main() -> None:
    """Run every truth and seed; print the figures and the two ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6)
    parser.add_argument("--poses", type=int, default=50)
    args = parser.parse_args()
    robot = load_robot("ur5")
    print(f"complete model, {args.poses} poses, {NOISE_M * 1e3} mm noise, {args.seeds} seeds")
    print(f"{'truth':<20}{'case':<22}{'mean RMS mm':>12}{'ratio':>10}{'worst':>8}")
    everything = []
    for spec in truths():
        cells = [one_cell(robot, spec, seed, args.poses) for seed in range(args.seeds)]
        everything += cells
        _print_rows(spec, cells)
    print()
    _print_rows("all", everything)


def _print_rows(spec: str, cells: list[dict[str, float]]) -> None:
    """Mean RMS of each fit; ratios to plain LS (clean) or to the reference (outliers)."""
    pairs = (
        ("clean linear", "clean linear"),
        ("clean default", "clean linear"),
        ("outliers reference", "outliers reference"),
        ("outliers default", "outliers reference"),
        ("outliers linear", "outliers reference"),
    )
    for key, against in pairs:
        values = np.array([c[key] for c in cells])
        ratio = values / np.array([c[against] for c in cells])
        print(f"{spec:<20}{key:<22}{values.mean():>12.4f}{ratio.mean():>10.3f}{ratio.max():>8.3f}")


if __name__ == "__main__":
    main()
