"""The GA's fitness: a whole population's position error in one batched call.

Two fitnesses (``CalibrationSettings.fitness``):
    ``absolute`` (default): the RMS position error over the poses, mm;
    ``paper``: eq. 6 as printed, the sum over poses of the root of squared *relative*
    coordinate differences. It divides by measured coordinates, which can be zero. It
    has eq. 6's position terms only: :class:`CalibrationSettings` refuses it with
    measured orientations.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from study.errors import IdentificationError
from study.models import FitModel

from ._settings import CalibrationSettings

#: ``paper`` refuses measured coordinates smaller than this fraction of the median
#: |coordinate|: it divides by them, and one such coordinate would outweigh all the others
#: (relative, so that the guard means the same in a 0.5 m cell and a 5 m one).
PAPER_MIN_RELATIVE_COORDINATE = 1e-6


def _fitness_function(
    model: FitModel,
    q: np.ndarray,
    measured: np.ndarray,
    settings: CalibrationSettings,
    sigma: np.ndarray,
    index: np.ndarray,
) -> Callable[[np.ndarray], np.ndarray]:
    """The batched GA fitness of normalised individuals z (P, r) -> (P,).

    Args:
        model: the parameterization fitted (its ``batch(q)``).
        q: shape (N, 6), the GA's poses (rad).
        measured: shape (N, c), their targets in m.
        settings: gives the fitness, ``absolute`` (mm) or ``paper``.
        sigma: shape (n,), the search sigmas (SI units): x = z · sigma on ``index``.
        index: shape (r,), the parameters fitted.
    """
    positions_of = model.batch(q)
    if settings.fitness == "paper":
        typical = float(np.median(np.abs(measured)))
        small = np.argwhere(np.abs(measured) < PAPER_MIN_RELATIVE_COORDINATE * typical)
        if small.size or typical == 0:
            row, axis = small[0] if small.size else (0, 0)
            raise IdentificationError(
                f"fitness 'paper' (eq. 6) divides by measured coordinates: pose {row} has "
                f"{'xyz'[axis]} = {measured[row, axis]:g} m, below {PAPER_MIN_RELATIVE_COORDINATE:g} "
                f"of the median |coordinate| {typical:g} m; use fitness 'absolute'"
            )

    def fitness(z: np.ndarray) -> np.ndarray:
        x = np.zeros((z.shape[0], model.n))
        x[:, index] = z * sigma[index]
        with np.errstate(all="ignore"):
            error = positions_of(x) - measured[None]
            if settings.fitness == "paper":
                return np.sum(np.sqrt(np.sum((error / measured[None]) ** 2, axis=2)), axis=1)
            return np.sqrt(np.mean(np.sum(error**2, axis=2), axis=1)) * 1e3

    return fitness
