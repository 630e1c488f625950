"""Identification: the paper's GA, a least-squares stage, and their honest record.

Methods:
    ``ga``: the paper's method (:mod:`study.ga`) on the identifiable parameters;
    ``lm``: Levenberg-Marquardt (:mod:`study.lsq`, the minimiser of
    ``scipy.optimize.least_squares``' cost) with the exact Jacobian, from zero;
    ``ga+lm`` (default): the GA finds the basin, least squares polishes.

Only the parameters the data can see are fitted (QR with column pivoting, see
:mod:`study.identifiability`); the others stay at their prior value (zero) and are
reported as such. Fitting all 24 D-H offsets lets θ5 and a5 drift by degrees while
the fit looks good.

Fitness functions for the GA:
    ``absolute`` (default): the RMS position error over the poses, mm;
    ``paper``: eq. 6 as printed, the sum over poses of the root of squared *relative*
    coordinate differences. It divides by measured coordinates, which can be zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from study.errors import IdentificationError
from study.models import KinematicModel, Parameterization

from ._ga import GAResult, GASettings, run_ga
from ._identifiability import IdentifiabilityReport, analyse
from ._lsq import least_squares

METHODS = ("ga", "lm", "ga+lm")
FITNESSES = ("absolute", "paper")
LOSSES = ("linear", "soft_l1", "huber")
REFERENCE_POSES = 100
MAD_TO_SIGMA = 1.4826
PAPER_MIN_COORDINATE_M = 1e-9
#: A re-analysis at the fit may add parameters only while the problem stays this well
#: conditioned: near-parallel joints otherwise "see" D-H d offsets that walk to hundreds
#: of metres (as UR controllers store them).
CONDITION_LIMIT = 1e4
#: With ga+lm, the GA hands over after this many generations without progress.
GA_LM_STALL = 30


@dataclass(frozen=True)
class CalibrationSettings:
    """How to calibrate.

    Attributes:
        method: ``ga``, ``lm`` or ``ga+lm``.
        fitness: GA fitness, ``absolute`` or ``paper``.
        prior_length_mm, prior_angle_deg: prior sigmas of the offsets; the GA searches
            ``±ga.bound`` of them.
        ga: :class:`study.ga.GASettings`. Its ``threshold`` is in the fitness' unit
            (mm for ``absolute``); with ``ga+lm`` and ``threshold == 0`` the GA stops at
            ``basin_mm`` (or after ``GA_LM_STALL`` generations without progress).
        basin_mm: the GA's stop for ``ga+lm``: least squares takes it from there.
        ga_poses: the GA uses at most this many training poses (all of them go to
            least squares).
        loss: least-squares loss, ``linear``, ``soft_l1`` or ``huber``.
        outlier_sigma: with a robust loss, rows whose residual exceeds this many
            sigmas are listed as outliers and left out of a final linear refit.
        holdout: fraction of rows held out for judging (0 to < 1).
        orientation_weight_mm_per_deg: above 0, measured orientations enter the fit and
            the GA's fitness: a rotation error of 1° counts about as much as √2 × this many
            mm of position error (the rotation matrix entries are weighted; 0: off).
        seed: feeds the GA, the holdout split and the GA pose subset.
    """

    method: str = "ga+lm"
    fitness: str = "absolute"
    prior_length_mm: float = 1.0
    prior_angle_deg: float = 0.1
    ga: GASettings = field(default_factory=GASettings)
    basin_mm: float = 0.3
    ga_poses: int = 50
    loss: str = "soft_l1"
    outlier_sigma: float = 5.0
    holdout: float = 0.0
    orientation_weight_mm_per_deg: float = 0.0
    seed: int = 0

    def __post_init__(self):
        checks = [
            (
                self.method in METHODS,
                f"method {self.method!r}: expected one of {', '.join(METHODS)}",
            ),
            (
                self.fitness in FITNESSES,
                f"fitness {self.fitness!r}: expected one of {', '.join(FITNESSES)}",
            ),
            (self.loss in LOSSES, f"loss {self.loss!r}: expected one of {', '.join(LOSSES)}"),
            (self.prior_length_mm > 0 and self.prior_angle_deg > 0, "prior sigmas must be > 0"),
            (0 <= self.holdout < 1, f"holdout {self.holdout}: expected a fraction in [0, 1)"),
            (self.ga.population >= 2, f"GA population {self.ga.population}: expected at least 2"),
            (
                self.ga.generations >= 1,
                f"GA generations {self.ga.generations}: expected at least 1",
            ),
            (self.ga_poses >= 1, f"ga_poses {self.ga_poses}: expected at least 1"),
            (self.outlier_sigma > 0, f"outlier_sigma {self.outlier_sigma}: expected > 0"),
            (
                self.orientation_weight_mm_per_deg >= 0,
                f"orientation weight {self.orientation_weight_mm_per_deg}: expected >= 0",
            ),
            (
                self.orientation_weight_mm_per_deg == 0 or self.fitness == "absolute",
                "fitness 'paper' is for positions: use fitness 'absolute' with orientations",
            ),
        ]
        for ok, message in checks:
            if not ok:
                raise IdentificationError(message)


def residual_stats_mm(errors_m: np.ndarray) -> dict:
    """RMS, mean and max of per-row position errors (N, 3) in m, as mm."""
    norms = np.linalg.norm(errors_m, axis=1) * 1e3 if len(errors_m) else np.zeros(0)
    if norms.size == 0:
        return {"rows": 0, "rms_mm": None, "mean_mm": None, "max_mm": None}
    return {
        "rows": int(norms.size),
        "rms_mm": float(np.sqrt(np.mean(norms**2))),
        "mean_mm": float(np.mean(norms)),
        "max_mm": float(np.max(norms)),
    }


@dataclass
class CalibrationResult:
    """A calibration and its quality figures.

    Attributes:
        model: the :class:`study.parameterization.Parameterization` fitted.
        x: shape (n,), the identified parameters (SI units).
        std: shape (n,), their standard deviations from the fit covariance (NaN if fixed).
        identified: shape (n,) bool, whether the data could identify each one.
        identifiability: the report on the training rows.
        residuals: ``{"train": {"before": .., "after": ..}, "holdout": {...}}`` in mm.
        noise_mm: the per-axis noise sigma estimated from the final residuals, mm.
        outlier_rows: file line numbers of the rows flagged as outliers.
        ga: the GA's result (or None).
        lm: a dict about the least-squares stage (or None).
        train_index, holdout_index: row indices into the measurements.
        settings: what was asked.
    """

    model: KinematicModel
    x: np.ndarray
    std: np.ndarray
    identified: np.ndarray
    identifiability: IdentifiabilityReport
    residuals: dict
    noise_mm: float
    outlier_rows: list
    ga: GAResult | None
    lm: dict | None
    train_index: np.ndarray
    holdout_index: np.ndarray
    settings: CalibrationSettings
    timing_s: dict = field(default_factory=dict)

    def parameters(self) -> list[dict]:
        """One dict per parameter: name, unit, value, std, identified."""
        return [
            {
                "name": name,
                "unit": unit,
                "value": float(value),
                "std": None if not math.isfinite(std) else float(std),
                "identified": bool(ok),
            }
            for name, unit, value, std, ok in zip(
                self.model.names, self.model.units, self.x, self.std, self.identified, strict=True
            )
        ]


def split_rows(n: int, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A seeded split of ``n`` rows into training and holdout indices (each sorted)."""
    n_holdout = int(round(fraction * n))
    order = np.random.default_rng(seed).permutation(n)
    return np.sort(order[n_holdout:]), np.sort(order[:n_holdout])


def stacked_jacobian(model, q: np.ndarray, x: np.ndarray) -> np.ndarray:
    return model.jacobians(q, x).reshape(-1, model.n)


def check_identifiable(
    model, q: np.ndarray, where: str, jacobian: np.ndarray | None = None
) -> IdentifiabilityReport:
    """Analyse the poses; refuse too few rows or a rank below what random poses give.

    Args:
        jacobian: the stacked Jacobian of ``q`` at zero, if the caller has it already.
    """
    reference_q = model.robot.sample_configurations(REFERENCE_POSES, np.random.default_rng(0))
    reference = analyse(stacked_jacobian(model, reference_q, np.zeros(model.n)), model.names)
    needed = math.ceil(reference.rank / 3)
    if len(q) < needed:
        raise IdentificationError(
            f"{where}: {len(q)} training rows; the {reference.rank} identifiable parameters need at least {needed} rows"
        )
    if jacobian is None:
        jacobian = stacked_jacobian(model, q, np.zeros(model.n))
    report = analyse(jacobian, model.names)
    if report.rank < reference.rank:
        unseen = [name for name in report.unidentifiable if name not in reference.unidentifiable]
        raise IdentificationError(
            f"{where}: the poses leave the identification rank-deficient (rank {report.rank} of "
            f"{reference.rank}); they cannot see {', '.join(unseen)}: measure more varied configurations"
        )
    return report


def _fit_targets(model, measurements, settings):
    """The model the fit sees and what it fits: positions, or positions and orientations."""
    if settings.orientation_weight_mm_per_deg == 0:
        return model, measurements.positions_m
    where = str(measurements.source)
    if measurements.quaternions is None:
        raise IdentificationError(
            f"{where}: an orientation weight was given but the file has no orientation "
            "columns (qw,qx,qy,qz, or a mapping's roll,pitch,yaw / rx,ry,rz)"
        )
    if not hasattr(model, "poses"):
        raise IdentificationError(
            f"{where}: orientations can be fitted with the dh and complete models, not {model.describe()}"
        )
    from study.models import WithOrientation

    weight_m = settings.orientation_weight_mm_per_deg * 1e-3 / math.radians(1.0)
    fit_model = WithOrientation(model, weight_m)
    return fit_model, fit_model.targets(measurements.positions_m, measurements.quaternions)


def effective_sigma(jacobian: np.ndarray, index: np.ndarray, prior: np.ndarray) -> np.ndarray:
    """The prior sigma of each fitted parameter once the unfitted ones are folded into it.

    Holding a parameter at zero moves what the data see onto the fitted ones: the fitted
    values that reproduce a robot are x_I + A·x_F, with A = −J_I⁺·J_F. Their prior
    covariance is Σ_I + A·Σ_F·Aᵀ. The GA searches, and least squares scales, in these
    sigmas (e.g. on a UR5 ``d_a_m[5]`` takes up 0.0823 m × ``d_theta_rad[4]``, which is
    held at zero; the other way round θ5 would have to take up several times its prior).

    Args:
        jacobian: shape (M, n), the stacked identification Jacobian.
        index: the fitted parameters.
        prior: shape (n,), the prior sigmas.

    Returns:
        Shape (n,): the prior with the fitted entries replaced.
    """
    fixed = np.setdiff1d(np.arange(jacobian.shape[1]), index)
    out = prior.copy()
    if fixed.size:
        a = -np.linalg.lstsq(jacobian[:, index], jacobian[:, fixed], rcond=None)[0]
        out[index] = np.sqrt(prior[index] ** 2 + (a**2) @ prior[fixed] ** 2)
    return out


def _fitness_function(model, q, measured, settings, sigma, index):
    """The batched GA fitness of normalised individuals z (P, r) -> (P,)."""
    positions_of = model.batch(q)
    if settings.fitness == "paper":
        small = np.argwhere(np.abs(measured) < PAPER_MIN_COORDINATE_M)
        if small.size:
            row, axis = small[0]
            raise IdentificationError(
                f"fitness 'paper' (eq. 6) divides by measured coordinates: pose {row} has "
                f"{'xyz'[axis]} = {measured[row, axis]:g} m; use fitness 'absolute'"
            )

    def fitness(z):
        x = np.zeros((z.shape[0], model.n))
        x[:, index] = z * sigma[index]
        with np.errstate(all="ignore"):
            error = positions_of(x) - measured[None]
            if settings.fitness == "paper":
                return np.sum(np.sqrt(np.sum((error / measured[None]) ** 2, axis=2)), axis=1)
            return np.sqrt(np.mean(np.sum(error**2, axis=2), axis=1)) * 1e3

    return fitness


def _least_squares(model, q, measured, x0, index, sigma, loss, f_scale):
    x_full = x0.copy()
    at_poses = model.at(q)

    def residual(xr):
        x_full[index] = xr
        return (at_poses.positions(x_full) - measured).ravel()

    def jacobian(xr):
        x_full[index] = xr
        return at_poses.jacobians(x_full)[:, :, index].reshape(-1, len(index))

    result = least_squares(
        residual,
        jacobian,
        x0[index],
        x_scale=sigma[index],
        loss=loss,
        f_scale=f_scale,
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=200,
    )
    x = x0.copy()
    x[index] = result.x
    return x, result


def _lm_stage(model, q, measured, x0, index, sigma, settings, rows):
    """Least squares, robust if asked: returns x, the std, the outlier rows, a record."""
    record = {"loss": settings.loss}
    keep = np.ones(len(q), bool)
    if settings.loss == "linear":
        x, result = _least_squares(model, q, measured, x0, index, sigma, "linear", 1.0)
    else:
        x, _ = _least_squares(model, q, measured, x0, index, sigma, "linear", 1.0)
        axis_residuals = (model.positions(q, x) - measured).ravel()
        scale = max(MAD_TO_SIGMA * float(np.median(np.abs(axis_residuals))), 1e-7)
        x, result = _least_squares(model, q, measured, x, index, sigma, settings.loss, scale)
        axis_residuals = model.positions(q, x) - measured
        scale = max(MAD_TO_SIGMA * float(np.median(np.abs(axis_residuals))), 1e-7)
        norms = np.linalg.norm(axis_residuals[:, :3], axis=1)
        keep = norms <= settings.outlier_sigma * scale * math.sqrt(3)
        record["robust_scale_mm"] = scale * 1e3
        if keep.sum() * 3 < len(index) + 1:
            keep[:] = True
        if not keep.all():
            x, result = _least_squares(
                model, q[keep], measured[keep], x, index, sigma, "linear", 1.0
            )
    residual = (model.positions(q[keep], x) - measured[keep])[:, :3].ravel()
    dof = max(residual.size - len(index), 1)
    noise = math.sqrt(float(residual @ residual) / dof)
    jac = model.jacobians(q[keep], x)[:, :, index].reshape(-1, len(index))
    std = np.full(model.n, np.nan)
    try:
        covariance = noise**2 * np.linalg.inv(jac.T @ jac)
        std[index] = np.sqrt(np.clip(np.diag(covariance), 0, None))
    except np.linalg.LinAlgError:
        pass
    record.update(nfev=int(result.nfev), status=int(result.status), message=str(result.message))
    outliers = [int(r) for r in np.asarray(rows)[~keep]]
    return x, std, outliers, noise, record


def calibrate(
    robot,
    measurements,
    settings: CalibrationSettings = CalibrationSettings(),
    model=None,
    progress: bool = True,
) -> CalibrationResult:
    """Identify the robot's kinematics from measured tool positions.

    Args:
        robot: a :class:`study.robot.Robot`.
        measurements: a :class:`study.measurements.Measurements` (positions in the base frame).
        settings: :class:`CalibrationSettings`.
        model: a :class:`study.parameterization.Parameterization` (default: ``dh``), e.g.
            from :func:`build_model`.
        progress: show progress bars.

    Returns:
        A :class:`CalibrationResult`.
    """
    import time

    model = model or Parameterization(robot, "dh")
    where = str(measurements.source)
    q_all, measured_all = measurements.q, measurements.positions_m
    train, holdout = split_rows(len(q_all), settings.holdout, settings.seed)
    fit_model, targets = _fit_targets(model, measurements, settings)
    q, measured, targets = q_all[train], measured_all[train], targets[train]
    timing = {}
    clock = time.perf_counter()
    jacobian_at_zero = stacked_jacobian(fit_model, q, np.zeros(model.n))
    report = check_identifiable(fit_model, q, where, jacobian_at_zero)
    index = report.identifiable
    prior = model.prior_sigma(
        settings.prior_length_mm * 1e-3, math.radians(settings.prior_angle_deg)
    )
    sigma = effective_sigma(jacobian_at_zero, index, prior)
    timing["identifiability_s"] = time.perf_counter() - clock

    x = np.zeros(model.n)
    ga_result = None
    if "ga" in settings.method:
        clock = time.perf_counter()
        rng = np.random.default_rng(settings.seed)
        subset = np.sort(rng.choice(len(q), size=min(settings.ga_poses, len(q)), replace=False))
        ga_settings = replace(settings.ga, seed=settings.seed)
        if (
            settings.method == "ga+lm"
            and ga_settings.threshold == 0
            and settings.fitness == "absolute"
        ):
            ga_settings = replace(ga_settings, threshold=settings.basin_mm)
        if settings.method == "ga+lm" and ga_settings.stall == 0:
            ga_settings = replace(ga_settings, stall=GA_LM_STALL)
        fitness = _fitness_function(fit_model, q[subset], targets[subset], settings, sigma, index)
        ga_result = run_ga(fitness, len(index), ga_settings, progress=progress)
        x[index] = ga_result.best * sigma[index]
        timing["ga_s"] = time.perf_counter() - clock

    std = np.full(model.n, np.nan)
    outliers: list = []
    lm_record = None
    if "lm" in settings.method:
        clock = time.perf_counter()
        x, std, outliers, noise, lm_record = _lm_stage(
            fit_model, q, targets, x, index, sigma, settings, measurements.rows[train]
        )
        # What the data see can depend on where the fit lands (a marker found off axis 6
        # makes its rotation visible): analyse again there, and refit if more is seen.
        # Parameters are added only if the data then pin them down better than the prior.
        refined = analyse(stacked_jacobian(fit_model, q, x), model.names)
        if refined.rank > report.rank and refined.condition_number <= CONDITION_LIMIT:
            added = np.setdiff1d(refined.identifiable, index)
            again = _lm_stage(
                fit_model,
                q,
                targets,
                x,
                refined.identifiable,
                sigma,
                settings,
                measurements.rows[train],
            )
            if np.all(again[1][added] < sigma[added]):
                report, index = refined, refined.identifiable
                x, std, outliers, noise, lm_record = again
                lm_record["added_at_fit"] = [model.names[i] for i in added]
        timing["lm_s"] = time.perf_counter() - clock
    else:
        residual = (model.positions(q, x) - measured).ravel()
        noise = math.sqrt(float(residual @ residual) / max(residual.size - len(index), 1))

    nominal = np.zeros(model.n)
    residuals = {}
    for label, rows in (("train", train), ("holdout", holdout)):
        qs, ms = q_all[rows], measured_all[rows]
        residuals[label] = {
            "before": residual_stats_mm(
                model.positions(qs, nominal) - ms if len(rows) else np.zeros((0, 3))
            ),
            "after": residual_stats_mm(
                model.positions(qs, x) - ms if len(rows) else np.zeros((0, 3))
            ),
        }
    identified = np.zeros(model.n, bool)
    identified[index] = True
    return CalibrationResult(
        model,
        x,
        std,
        identified,
        report,
        residuals,
        noise * 1e3,
        outliers,
        ga_result,
        lm_record,
        train,
        holdout,
        settings,
        timing,
    )


def fit_subspace(
    model, q: np.ndarray, measured: np.ndarray, identified: np.ndarray, prior_sigma: np.ndarray
) -> np.ndarray:
    """Plain least squares of the parameters marked ``identified`` (n,) bool, from zero.

    Used to find what a perfect calibration would give (noise-free data, many poses).
    """
    index = np.flatnonzero(identified)
    x, _ = _least_squares(model, q, measured, np.zeros(model.n), index, prior_sigma, "linear", 1.0)
    return x
