"""The paper's genetic algorithm, with DEAP: tournament selection, SBX crossover,
Gaussian mutation, a hall of fame, and a whole population evaluated as one batch.

The search runs in normalised coordinates ``z = x / sigma`` inside the box
``[-bound, bound]``, so that metres and radians mutate alike. DEAP's ``creator``
classes are made on first use, never at import.

Example:
    >>> import numpy as np
    >>> def sphere(z):                         # (P, n) -> (P,)
    ...     return np.sum((z - 0.5) ** 2, axis=1)
    >>> result = run_ga(sphere, 3, GASettings(population=60, generations=80, seed=1), progress=False)
    >>> bool(result.best_fitness < 1e-3)
    True
"""

from __future__ import annotations

import copy
import random
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

INVALID_FITNESS = 1e30


@dataclass(frozen=True)
class GASettings:
    """Settings of the genetic algorithm.

    Attributes:
        population: individuals per generation (>= 2).
        generations: the most generations (>= 1).
        threshold: stop when the best fitness is at or below this (the paper's step 8).
        crossover_probability, mutation_probability: per pair / per individual.
        tournament: tournament size.
        eta: SBX crowding degree.
        mutation_sigma: start and end of the Gaussian mutation sigma (normalised units),
            decaying geometrically over the generations.
        bound: the box half-width in prior sigmas.
        elite: hall-of-fame members copied into each new generation.
        stall: stop after this many generations without a 0.1 % improvement of the best
            (0: never).
        seed: feeds ``random`` and NumPy.
    """

    population: int = 200
    generations: int = 300
    threshold: float = 0.0
    crossover_probability: float = 0.9
    mutation_probability: float = 0.5
    tournament: int = 3
    eta: float = 15.0
    mutation_sigma: tuple[float, float] = (0.5, 0.005)
    bound: float = 3.0
    elite: int = 2
    stall: int = 0
    seed: int = 0


@dataclass
class GAResult:
    """What the GA found, with its own record.

    Attributes:
        best: shape (n,), the best individual, normalised units.
        best_fitness: its fitness.
        generations: generations run.
        evaluations: fitness evaluations made.
        logbook: DEAP's Logbook (gen, nevals, min, median, max).
        stopped_by: ``"threshold"``, ``"generations"`` or ``"stall"``.
    """

    best: np.ndarray
    best_fitness: float
    generations: int
    evaluations: int
    logbook: object
    stopped_by: str

    def logbook_csv(self) -> str:
        """The logbook as CSV text (gen, nevals, min, median, max)."""
        lines = ["gen,nevals,min,median,max"]
        for record in self.logbook:
            lines.append(",".join(repr(record[k]) if isinstance(record[k], float) else str(record[k]) for k in ("gen", "nevals", "min", "median", "max")))
        return "\n".join(lines) + "\n"


def _creator():
    from deap import base, creator

    if not hasattr(creator, "StudyFitness"):
        creator.create("StudyFitness", base.Fitness, weights=(-1.0,))
        creator.create("StudyIndividual", np.ndarray, fitness=creator.StudyFitness)
    return creator


def _assign(individuals, fitness_batch):
    if not individuals:
        return 0
    values = np.asarray(fitness_batch(np.array(individuals)), dtype=float)
    values = np.where(np.isfinite(values), values, INVALID_FITNESS)
    for individual, value in zip(individuals, values, strict=True):
        individual.fitness.values = (float(value),)
    return len(individuals)


def run_ga(
    fitness_batch: Callable[[np.ndarray], np.ndarray],
    n_genes: int,
    settings: GASettings = GASettings(),
    initial: np.ndarray | None = None,
    progress: bool = True,
) -> GAResult:
    """Minimise ``fitness_batch`` over the box ``[-bound, bound]^n_genes``.

    Args:
        fitness_batch: maps a population, shape (P, n_genes), to fitness values (P,).
            Non-finite values count as the worst fitness; the GA carries on.
        n_genes: number of genes.
        settings: :class:`GASettings`.
        initial: optional shape (n_genes,) individual seeded into the first generation.
        progress: show a tqdm progress bar.

    Returns:
        A :class:`GAResult`.
    """
    from deap import base, tools
    from tqdm import tqdm

    creator = _creator()
    random.seed(settings.seed)
    rng = np.random.default_rng(settings.seed)
    b = settings.bound
    toolbox = base.Toolbox()
    toolbox.register("select", tools.selTournament, tournsize=settings.tournament)
    toolbox.register("mate", tools.cxSimulatedBinaryBounded, eta=settings.eta, low=-b, up=b)

    start = np.clip(rng.normal(0.0, 1.0, (settings.population, n_genes)), -b, b)
    if initial is not None:
        start[0] = np.clip(initial, -b, b)
    population = [creator.StudyIndividual(row) for row in start]
    evaluations = _assign(population, fitness_batch)
    hall = tools.HallOfFame(max(settings.elite, 1), similar=np.array_equal)
    hall.update(population)
    logbook = tools.Logbook()
    logbook.header = ["gen", "nevals", "min", "median", "max"]

    def record(gen, nevals):
        values = np.array([ind.fitness.values[0] for ind in population])
        logbook.record(gen=gen, nevals=nevals, min=float(values.min()), median=float(np.median(values)), max=float(values.max()))

    record(0, evaluations)
    sigma_start, sigma_end = settings.mutation_sigma
    stopped_by = "generations"
    generation = 0
    bar = tqdm(total=settings.generations, desc="GA", unit="gen", disable=not progress, leave=False)
    best_so_far, improved_at = hall[0].fitness.values[0], 0
    while generation < settings.generations:
        best = hall[0].fitness.values[0]
        if best <= settings.threshold:
            stopped_by = "threshold"
            break
        if best < best_so_far * 0.999:
            best_so_far, improved_at = best, generation
        if settings.stall and generation - improved_at >= settings.stall:
            stopped_by = "stall"
            break
        generation += 1
        fraction = generation / max(settings.generations, 1)
        sigma = sigma_start * (sigma_end / sigma_start) ** fraction
        offspring = [copy.deepcopy(ind) for ind in toolbox.select(population, len(population))]
        for first, second in zip(offspring[::2], offspring[1::2], strict=False):
            if random.random() < settings.crossover_probability:
                toolbox.mate(first, second)
                del first.fitness.values, second.fitness.values
        for individual in offspring:
            if random.random() < settings.mutation_probability:
                tools.mutGaussian(individual, mu=0.0, sigma=sigma, indpb=min(1.0, 2.0 / n_genes))
                np.clip(individual, -b, b, out=individual)
                del individual.fitness.values
        invalid = [ind for ind in offspring if not ind.fitness.valid]
        nevals = _assign(invalid, fitness_batch)
        evaluations += nevals
        offspring.sort(key=lambda ind: ind.fitness.values[0])
        offspring[len(offspring) - settings.elite :] = [copy.deepcopy(ind) for ind in hall[: settings.elite]]
        population[:] = offspring
        hall.update(population)
        record(generation, nevals)
        bar.update(1)
        bar.set_postfix(best=f"{hall[0].fitness.values[0]:.4g}")
    bar.close()
    return GAResult(np.array(hall[0]), float(hall[0].fitness.values[0]), generation, evaluations, logbook, stopped_by)
