"""DEAP, fitted to a batched GA: its classes made on use, its own random stream, one array.

* ``creator`` classes (the fitness, the individual) are made on first use, never at import.
* DEAP's operators draw from the module ``random``; :func:`_deap_random` gives them a
  ``random.Random(seed)`` of their own while a GA runs.
* :class:`_Population` keeps P individuals as row views of one (P, n) array, so that
  offspring are one fancy-indexed copy; :class:`_Evaluator` scores a block of them in one
  call; :func:`_apply_flat` runs a gene-wise operator once over many individuals' genes.
* :func:`select_tournament`, :func:`blend` and :func:`mutate_gaussian` are DEAP's
  ``selTournament``, ``cxBlend`` and ``mutGaussian`` applied to a whole population at
  once in NumPy: each the operator's own formula, given the same draws (checked against
  DEAP's in ``tests/calibration/test_deap_batched.py``), drawn here from NumPy's generator.
"""

from __future__ import annotations

import importlib
import random
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

#: The fitness of an individual whose fitness is not finite (and before it is evaluated).
INVALID_FITNESS = 1e30
#: DEAP's operator modules, which draw from the module ``random`` (see :func:`_deap_random`).
DEAP_RANDOM_MODULES = ("deap.tools.selection", "deap.tools.crossover", "deap.tools.mutation")
_DEAP_RANDOM_LOCK = threading.RLock()


def _creator() -> Any:
    """DEAP's ``creator`` with the study's fitness and individual classes (made once)."""
    from deap import base, creator

    if not hasattr(creator, "StudyFitness"):
        creator.create("StudyFitness", base.Fitness, weights=(-1.0,))
        creator.create("StudyIndividual", np.ndarray, fitness=creator.StudyFitness)
    return creator


@contextmanager
def _deap_random(seed: int) -> Iterator[random.Random]:
    """Give DEAP's operators a ``random.Random(seed)`` stream of their own while the GA runs.

    They call the module ``random`` directly; a stream shared with the rest of the process
    breaks the seeded determinism as soon as another thread draws from it (a Dask worker's
    event loop does, between our calls). GA runs in one process take turns here.
    """
    modules: list[Any] = [importlib.import_module(name) for name in DEAP_RANDOM_MODULES]
    with _DEAP_RANDOM_LOCK:
        saved = [module.random for module in modules]
        stream = random.Random(seed)
        for module in modules:
            module.random = stream
        try:
            yield stream
        finally:
            for module, original in zip(modules, saved, strict=True):
                module.random = original


class _Population:
    """P individuals backed by one (P, n) array: ``individuals[i]`` is a view of row i."""

    def __init__(self, creator: Any, genes: np.ndarray):
        self.genes = np.ascontiguousarray(genes, dtype=float)
        self.weight = creator.StudyFitness.weights[0]
        self.values = np.full(len(self.genes), INVALID_FITNESS)
        self.individuals: list[Any] = []
        for row in self.genes:
            individual = row.view(creator.StudyIndividual)
            individual.fitness = creator.StudyFitness()
            self.individuals.append(individual)

    def set(self, genes: np.ndarray, values: np.ndarray) -> None:
        """Overwrite every row and fitness (the views see the new rows).

        The fitness is stored as DEAP keeps it, ``wvalues`` (value x weight): what
        ``fitness.values = (value,)`` stores, without its checks, 200 times a generation
        (the hall of fame compares them; the tournaments compare ``values``).
        """
        self.genes[...] = genes
        self.values[...] = values
        weighted = (self.values * self.weight).tolist()
        for individual, value in zip(self.individuals, weighted, strict=True):
            individual.fitness.wvalues = (value,)


class _Evaluator:
    """Calls ``fitness_batch`` on a (k, n) block; non-finite values become INVALID_FITNESS."""

    def __init__(self, fitness_batch: Callable[[np.ndarray], np.ndarray]):
        self.fitness_batch, self.clock = fitness_batch, time.perf_counter
        self.evaluations, self.seconds = 0, 0.0

    def __call__(self, genes: np.ndarray) -> np.ndarray:
        if len(genes) == 0:
            return np.zeros(0)
        start = self.clock()
        values = np.asarray(self.fitness_batch(genes), dtype=float).reshape(-1)
        self.seconds += self.clock() - start
        if values.shape[0] != genes.shape[0]:
            raise ValueError(
                f"fitness_batch returned {values.shape[0]} values for {genes.shape[0]} individuals"
            )
        self.evaluations += len(genes)
        return np.where(np.isfinite(values), values, INVALID_FITNESS)


def _apply_flat(
    operator: Callable[..., Any], rows: np.ndarray, *others: np.ndarray, **kwargs: Any
) -> list[np.ndarray]:
    """Apply a gene-wise DEAP operator once to the concatenated genes of ``rows``, ``others``."""
    flats = [block.ravel().tolist() for block in (rows, *others)]
    operator(*flats, **kwargs)
    return [np.array(flat).reshape(rows.shape) for flat in flats]


def select_tournament(
    values: np.ndarray, k: int, tournsize: int, rng: np.random.Generator
) -> np.ndarray:
    """DEAP's ``selTournament`` on a minimised fitness, batched: the ``k`` winners' indices.

    DEAP draws each tournament's ``tournsize`` aspirants with ``random.choice`` (uniform,
    with replacement) and keeps ``max(aspirants, key=fitness)``: with the weight -1, the
    first aspirant of the lowest value. Here all ``k x tournsize`` aspirants are drawn at
    once (uniform on the rows) and ``argmin`` keeps the first lowest.

    Args:
        values: shape (P,), the fitness values (finite), lower is better.
        k: tournaments to run.
        tournsize: aspirants per tournament.
        rng: draws the aspirants.

    Returns:
        Shape (k,), the index of each tournament's winner.
    """
    aspirants = rng.integers(0, len(values), size=(k, tournsize))
    return aspirants[np.arange(k), np.argmin(values[aspirants], axis=1)]


def blend(
    first: np.ndarray, second: np.ndarray, alpha: float, uniform: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """DEAP's ``cxBlend`` on pairs of rows, given its uniform draws: the two children.

    Gene by gene, as DEAP: ``gamma = (1 + 2 alpha) u - alpha`` from one uniform ``u`` on
    [0, 1), child one ``(1 - gamma) x1 + gamma x2``, child two ``gamma x1 + (1 - gamma) x2``.

    Args:
        first: shape (m, n), the first parent of each pair.
        second: shape (m, n), the second one.
        alpha: the blend's extent on each side of the parents.
        uniform: shape (m, n), the draws (``random.random()`` in DEAP).
    """
    gamma = (1.0 + 2.0 * alpha) * uniform - alpha
    return (1.0 - gamma) * first + gamma * second, gamma * first + (1.0 - gamma) * second


def mutate_gaussian(genes: np.ndarray, mu: float, sigma: float, normal: np.ndarray) -> np.ndarray:
    """DEAP's ``mutGaussian`` on the genes chosen to mutate, given its standard normal draws.

    DEAP adds ``random.gauss(mu, sigma)``, which is ``mu + z sigma`` for a standard normal
    ``z``, to each gene it draws (each with probability ``indpb``; the caller chooses the
    genes, with the same probability).

    Args:
        genes: shape (m,), the genes that mutate.
        mu: the Gaussian's mean.
        sigma: its standard deviation.
        normal: shape (m,), the standard normal draws ``z``.
    """
    return genes + (mu + normal * sigma)
