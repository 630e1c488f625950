"""How to calibrate: :class:`CalibrationSettings`, one frozen dataclass that checks itself.

The method, the GA's fitness and the least-squares loss are named from short lists
(:data:`METHODS`, :data:`FITNESSES`, :data:`study.calibration.LOSSES`); every other
field is checked for its range, and a bad value raises
:class:`study.errors.IdentificationError` naming it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from study.errors import IdentificationError

from ._ga import GASettings
from ._lsq import LOSSES

METHODS = ("ga", "lm", "ga+lm")
FITNESSES = ("absolute", "paper")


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
        outlier_sigma: with a robust loss, rows whose residual norm exceeds this many
            robust sigmas (per residual kind, see :mod:`study.calibration._robust`) are
            outliers; the final plain least-squares fit leaves them out.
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

    def __post_init__(self) -> None:
        """Refuse a setting out of its list or range (IdentificationError naming it)."""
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
