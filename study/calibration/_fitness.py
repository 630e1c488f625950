"""The GA's fitness: a whole population's position error in one batched call.

Two fitnesses (``CalibrationSettings.fitness``):
    ``absolute`` (default): the RMS position error over the poses, mm;
    ``paper``: eq. 6 as printed, the sum over poses of the root of squared *relative*
    coordinate differences. It divides by measured coordinates, which can be zero.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from study.errors import IdentificationError

from ._settings import CalibrationSettings

#: ``paper`` refuses measured coordinates smaller than this (m): it divides by them.
PAPER_MIN_COORDINATE_M = 1e-9


def _fitness_function(
    model: Any,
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
        small = np.argwhere(np.abs(measured) < PAPER_MIN_COORDINATE_M)
        if small.size:
            row, axis = small[0]
            raise IdentificationError(
                f"fitness 'paper' (eq. 6) divides by measured coordinates: pose {row} has "
                f"{'xyz'[axis]} = {measured[row, axis]:g} m; use fitness 'absolute'"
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
