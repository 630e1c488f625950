"""The paper's genetic algorithm, with DEAP, a whole population evaluated as one batch.

Tournament selection, crossover (blend or SBX), Gaussian mutation and a hall of fame.

The search runs in normalised coordinates ``z = x / sigma`` inside the box
``[-bound, bound]``, so that metres and radians mutate alike. DEAP's ``creator``
classes are made on first use, never at import.

How a generation runs (DEAP's toolbox, hall of fame and logbook; its operators batched):

* The population is one NumPy array (P, n); its individuals are ``creator`` instances that
  are row views of it, each with its DEAP fitness (the hall of fame keeps copies of them).
* The toolbox's operators are DEAP's, applied to the whole population at once in NumPy
  (:mod:`._deap`): ``selTournament`` (P tournaments of ``tournament`` aspirants drawn
  uniformly, the first lowest fitness wins), ``cxBlend`` (one uniform per gene of a
  pair, both children from it) and ``mutGaussian`` (``mu + z sigma`` added to each gene
  drawn). Each is DEAP's formula given the same draws, checked against DEAP's own
  operator in the tests; the draws come from NumPy's generator, seeded by ``seed``. The
  offspring are one fancy-indexed copy of the chosen rows (no deep copies).
* Which pairs mate, which offspring mutate and which of their genes (each with
  probability ``indpb = 2 / n``, mutGaussian's own) are drawn with NumPy too. Only the
  offspring that changed are evaluated, all in one batch call.
* The ``elite`` best of the hall of fame replace the worst offspring.
* SBX (``crossover="sbx"``) is DEAP's ``cxSimulatedBinaryBounded`` itself, applied to the
  concatenated genes of all the mating pairs in one call (gene i of a pair depends only on
  gene i of its parents, so this is the distribution of one call per pair), on a
  ``random.Random(seed)`` of its own while the GA runs, so that other threads drawing from
  the module ``random`` do not change the result.

A generation of 200 individuals with 19 genes costs about 0.35 ms of CPU besides the
fitness (1.2 ms with DEAP's operators called on flat Python lists, 5 ms with a deep copy
per selected individual and the operators called per pair and per mutant). The blend
crossover (BLX-0.5, the default) is used because DEAP's SBX runs some 30 Python float
operations per gene, about 1 ms more a generation; on the UR5 problem both reach the same
accuracy. See ``benchmarks/bench_identify.py``.

Example:
    >>> import numpy as np
    >>> def sphere(z):                         # (P, n) -> (P,)
    ...     return np.sum((z - 0.5) ** 2, axis=1)
    >>> settings = GASettings(population=60, generations=80, seed=1)
    >>> result = run_ga(sphere, 3, settings, progress=False)
    >>> bool(result.best_fitness < 1e-3)
    True
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._deap import (
    _apply_flat,
    _creator,
    _deap_random,
    _Evaluator,
    _Population,
    blend,
    mutate_gaussian,
    select_tournament,
)

CROSSOVERS = ("blend", "sbx")


@dataclass(frozen=True)
class GASettings:
    """Settings of the genetic algorithm.

    Attributes:
        population: individuals per generation (>= 2).
        generations: the most generations (>= 1).
        threshold: stop when the best fitness is at or below this (the paper's step 8).
        crossover_probability, mutation_probability: per pair / per individual.
        tournament: tournament size.
        eta: SBX crowding degree (``crossover="sbx"``).
        mutation_sigma: start and end of the Gaussian mutation sigma (normalised units),
            decaying geometrically over the generations.
        bound: the box half-width in prior sigmas.
        elite: hall-of-fame members copied into each new generation.
        stall: stop after this many generations without a 0.1 % improvement of the best
            (0: never).
        seed: feeds NumPy's generator (every draw of the blend GA) and, for SBX, DEAP's
            ``random.Random`` stream (its own, see :func:`_deap_random`).
        crossover: ``"blend"`` (DEAP's ``cxBlend``, children clipped to the box) or
            ``"sbx"`` (DEAP's ``cxSimulatedBinaryBounded``).
        blend_alpha: the blend crossover's extent on each side of the parents.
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
    crossover: str = "blend"
    blend_alpha: float = 0.5

    def __post_init__(self) -> None:
        """Refuse an unknown crossover or a mutation sigma that is not two positive numbers."""
        if self.crossover not in CROSSOVERS:
            raise ValueError(
                f"crossover {self.crossover!r}: expected one of {', '.join(CROSSOVERS)}"
            )
        sigma = self.mutation_sigma
        if not (
            isinstance(sigma, tuple | list)
            and len(sigma) == 2
            and all(isinstance(s, int | float) and math.isfinite(s) and s > 0 for s in sigma)
        ):
            raise ValueError(
                f"mutation_sigma {sigma!r}: expected (start, end), two finite numbers > 0"
            )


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
        fitness_s: seconds spent in ``fitness_batch`` (the rest of the run is the GA's own).
        elapsed_s: seconds the whole run took.
    """

    best: np.ndarray
    best_fitness: float
    generations: int
    evaluations: int
    logbook: Any
    stopped_by: str
    fitness_s: float = 0.0
    elapsed_s: float = 0.0

    def logbook_csv(self) -> str:
        """The logbook as CSV text (gen, nevals, min, median, max)."""
        lines = ["gen,nevals,min,median,max"]
        for record in self.logbook:
            lines.append(
                ",".join(
                    repr(record[k]) if isinstance(record[k], float) else str(record[k])
                    for k in ("gen", "nevals", "min", "median", "max")
                )
            )
        return "\n".join(lines) + "\n"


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
    with _deap_random(settings.seed):
        return _run(fitness_batch, n_genes, settings, initial, progress)


def _toolbox(settings: GASettings) -> Any:
    """DEAP's toolbox: tournament selection, the crossover asked for, Gaussian mutation.

    Selection, the blend crossover and the mutation are DEAP's operators batched over the
    population (:func:`._deap.select_tournament`, :func:`._deap.blend`,
    :func:`._deap.mutate_gaussian`: their formulas, NumPy's draws); SBX is DEAP's own
    ``cxSimulatedBinaryBounded``, on its ``random.Random`` stream.
    """
    from deap import base, tools

    b = settings.bound
    toolbox = base.Toolbox()
    toolbox.register("select", select_tournament, tournsize=settings.tournament)
    if settings.crossover == "sbx":
        toolbox.register("mate", tools.cxSimulatedBinaryBounded, eta=settings.eta, low=-b, up=b)
    else:
        toolbox.register("mate", blend, alpha=settings.blend_alpha)
    # Which genes mutate (each with probability indpb, as mutGaussian draws it) is drawn
    # in _offspring; mutate_gaussian then adds the Gaussian to exactly those.
    toolbox.register("mutate", mutate_gaussian, mu=0.0)
    return toolbox


class _Log:
    """DEAP's Logbook of a run: gen, nevals, min, median, max of each generation."""

    def __init__(self, size: int):
        from deap import tools

        self.logbook = tools.Logbook()
        self.logbook.header = ["gen", "nevals", "min", "median", "max"]
        self.middle = (size - 1) // 2, size // 2

    def record(self, gen: int, nevals: int, values: np.ndarray) -> None:
        ordered = np.sort(values)  # min, median (as np.median) and max at once
        median = (ordered[self.middle[0]] + ordered[self.middle[1]]) / 2
        self.logbook.record(
            gen=gen,
            nevals=nevals,
            min=float(ordered[0]),
            median=float(median),
            max=float(ordered[-1]),
        )


def _first_generation(
    rng: np.random.Generator,
    settings: GASettings,
    n_genes: int,
    initial: np.ndarray | None,
    evaluate: _Evaluator,
) -> _Population:
    """P individuals drawn from N(0, 1) clipped to the box (the first one ``initial``)."""
    b = settings.bound
    start = np.clip(rng.normal(0.0, 1.0, (settings.population, n_genes)), -b, b)
    if initial is not None:
        start[0] = np.clip(initial, -b, b)
    population = _Population(_creator(), start)
    population.set(start, evaluate(start))
    return population


def _offspring(
    toolbox: Any,
    population: _Population,
    rng: np.random.Generator,
    settings: GASettings,
    sigma: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Select, mate and mutate: the offspring's genes, their inherited values, which changed."""
    size, n_genes = population.genes.shape
    index = toolbox.select(population.values, size, rng=rng)
    genes, values = population.genes[index], population.values[index]
    changed = np.zeros(size, bool)
    pairs = np.arange(size // 2)
    mates = pairs[rng.random(pairs.size) < settings.crossover_probability]
    if mates.size:
        first, second = 2 * mates, 2 * mates + 1
        if settings.crossover == "sbx":  # DEAP's, gene by gene on its own stream
            genes[first], genes[second] = _apply_flat(toolbox.mate, genes[first], genes[second])
        else:
            uniform = rng.random((mates.size, n_genes))
            genes[first], genes[second] = toolbox.mate(genes[first], genes[second], uniform=uniform)
        changed[first] = changed[second] = True
    mutants = np.flatnonzero(rng.random(size) < settings.mutation_probability)
    indpb = min(1.0, 2.0 / n_genes)
    rows, columns = np.nonzero(rng.random((mutants.size, n_genes)) < indpb)
    if rows.size:
        rows = mutants[rows]
        normal = rng.standard_normal(rows.size)
        genes[rows, columns] = toolbox.mutate(genes[rows, columns], sigma=sigma, normal=normal)
        changed[rows] = True
    np.clip(genes, -settings.bound, settings.bound, out=genes)
    return genes, values, changed


def _replace(
    population: _Population, hall: Any, genes: np.ndarray, values: np.ndarray, elite: int
) -> None:
    """The next generation: the elite replace the worst offspring; the hall takes the best."""
    members = hall[:elite]
    if members:
        worst = np.argsort(values, kind="stable")[len(values) - len(members) :]
        genes[worst] = np.array(members)
        values[worst] = [member.fitness.values[0] for member in members]
    population.set(genes, values)
    # Only individuals better than the worst of a full hall can enter it.
    if len(hall) < hall.maxsize:
        hall.update(population.individuals)
    else:
        better = np.flatnonzero(values < hall[-1].fitness.values[0])
        hall.update([population.individuals[i] for i in better])


class _NoBar:
    """A progress bar that shows nothing (tqdm, 0.05 s to import, only when shown)."""

    def update(self, n: int) -> None:  # noqa: D102
        pass

    def set_postfix(self, **values: Any) -> None:  # noqa: D102
        pass

    def close(self) -> None:  # noqa: D102
        pass


def _progress_bar(total: int, progress: bool) -> Any:
    """The GA's progress bar (tqdm's) over ``total`` generations; a silent one without ``progress``."""
    if not progress:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc="GA", unit="gen", leave=False)


def _evolve(
    population: _Population,
    hall: Any,
    log: _Log,
    rng: np.random.Generator,
    evaluate: _Evaluator,
    settings: GASettings,
    progress: bool,
) -> tuple[int, str]:
    """Run generations until a stop: ``(generations run, stopped_by)``."""
    toolbox = _toolbox(settings)
    elite = min(max(settings.elite, 0), settings.population)
    sigma_start, sigma_end = settings.mutation_sigma
    stopped_by, generation = "generations", 0
    bar = _progress_bar(settings.generations, progress)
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
        genes, values, changed = _offspring(toolbox, population, rng, settings, sigma)
        nevals = int(changed.sum())
        values[changed] = evaluate(genes[changed])
        _replace(population, hall, genes, values, elite)
        log.record(generation, nevals, population.values)
        bar.update(1)
        if progress:
            bar.set_postfix(best=f"{hall[0].fitness.values[0]:.4g}", refresh=False)
    bar.close()
    return generation, stopped_by


def _run(
    fitness_batch: Callable[[np.ndarray], np.ndarray],
    n_genes: int,
    settings: GASettings,
    initial: np.ndarray | None,
    progress: bool,
) -> GAResult:
    from deap import tools

    started = time.perf_counter()
    rng = np.random.default_rng(settings.seed)
    evaluate = _Evaluator(fitness_batch)
    population = _first_generation(rng, settings, n_genes, initial, evaluate)
    hall = tools.HallOfFame(max(settings.elite, 1), similar=np.array_equal)
    hall.update(population.individuals)
    log = _Log(settings.population)
    log.record(0, evaluate.evaluations, population.values)
    generation, stopped_by = _evolve(population, hall, log, rng, evaluate, settings, progress)
    return GAResult(
        np.array(hall[0]),
        float(hall[0].fitness.values[0]),
        generation,
        evaluate.evaluations,
        log.logbook,
        stopped_by,
        fitness_s=evaluate.seconds,
        elapsed_s=time.perf_counter() - started,
    )
