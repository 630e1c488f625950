"""The paper's genetic algorithm, with DEAP: tournament selection, crossover (blend or
SBX), Gaussian mutation, a hall of fame, and a whole population evaluated as one batch.

The search runs in normalised coordinates ``z = x / sigma`` inside the box
``[-bound, bound]``, so that metres and radians mutate alike. DEAP's ``creator``
classes are made on first use, never at import.

How a generation runs (DEAP's operators do the selecting, crossing and mutating):

* The population is one NumPy array (P, n); its individuals are ``creator`` instances that
  are row views of it, each with its DEAP fitness. ``tools.selTournament`` picks P of
  them; the offspring are one fancy-indexed copy of the chosen rows (no deep copies).
* DEAP's crossover and mutation act gene by gene, each gene independently of the others
  (``cxBlend``, ``cxSimulatedBinaryBounded``: gene i of a pair from gene i of its parents;
  ``mutGaussian``: each gene with probability ``indpb``). Applied to the concatenated genes
  of all the mating pairs (or of all the mutated genes) in one call, as flat Python lists,
  they draw from exactly the distribution that one call per pair (per mutant) draws from,
  without the per-call and NumPy-scalar overhead.
* Which pairs mate, which offspring mutate and which of their genes (each with
  probability ``indpb = 2 / n``, mutGaussian's own draw) are drawn with NumPy;
  ``mutGaussian`` (with ``indpb=1``) adds the Gaussian to the genes drawn. Only the
  offspring that changed are evaluated, all in one batch call.
* The ``elite`` best of the hall of fame replace the worst offspring.
* DEAP's operators get a ``random.Random(seed)`` of their own while the GA runs, so that
  other threads drawing from the module ``random`` do not change the result.

A generation of 200 individuals with 19 genes costs about 1.2 ms of CPU besides the fitness
(about 5 ms before: a deep copy per selected individual, the operators called per pair and
per mutant on NumPy scalars). The blend crossover (BLX-0.5, the default) is used because
DEAP's SBX runs some 30 Python float operations per gene, about 1 ms more a generation; on
the UR5 problem both reach the same accuracy. See ``benchmarks/bench_identify.py``.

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

import importlib
import random
import threading
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

INVALID_FITNESS = 1e30
CROSSOVERS = ("blend", "sbx")
#: DEAP's operator modules, which draw from the module ``random`` (see :func:`_deap_random`).
DEAP_RANDOM_MODULES = ("deap.tools.selection", "deap.tools.crossover", "deap.tools.mutation")
_DEAP_RANDOM_LOCK = threading.RLock()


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
        seed: feeds DEAP's ``random.Random`` stream (its own, see :func:`_deap_random`)
            and NumPy's generator.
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

    def __post_init__(self):
        if self.crossover not in CROSSOVERS:
            raise ValueError(
                f"crossover {self.crossover!r}: expected one of {', '.join(CROSSOVERS)}"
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
    logbook: object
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


def _creator():
    from deap import base, creator

    if not hasattr(creator, "StudyFitness"):
        creator.create("StudyFitness", base.Fitness, weights=(-1.0,))
        creator.create("StudyIndividual", np.ndarray, fitness=creator.StudyFitness)
    return creator


@contextmanager
def _deap_random(seed: int):
    """Give DEAP's operators a ``random.Random(seed)`` stream of their own while the GA runs.

    They call the module ``random`` directly; a stream shared with the rest of the process
    breaks the seeded determinism as soon as another thread draws from it (a Dask worker's
    event loop does, between our calls). GA runs in one process take turns here.
    """
    modules = [importlib.import_module(name) for name in DEAP_RANDOM_MODULES]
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

    def __init__(self, creator, genes: np.ndarray):
        self.genes = np.ascontiguousarray(genes, dtype=float)
        self.weight = creator.StudyFitness.weights[0]
        self.values = np.full(len(self.genes), INVALID_FITNESS)
        self.individuals = []
        for slot in range(len(self.genes)):
            individual = self.genes[slot].view(creator.StudyIndividual)
            individual.fitness = creator.StudyFitness()
            individual.slot = slot
            self.individuals.append(individual)

    def set(self, genes: np.ndarray, values: np.ndarray) -> None:
        """Overwrite every row and fitness (the views see the new rows).

        The fitness is stored as DEAP keeps it, ``wvalues`` (value x weight): what
        ``fitness.values = (value,)`` stores, without its checks, 200 times a generation.
        The same weighted value is also the plain float ``weighted`` that tournaments
        compare (one attribute lookup, not two and a tuple).
        """
        self.genes[...] = genes
        self.values[...] = values
        weighted = (self.values * self.weight).tolist()
        for individual, value in zip(self.individuals, weighted, strict=True):
            individual.fitness.wvalues = (value,)
            individual.weighted = value


class _Evaluator:
    """Calls ``fitness_batch`` on a (k, n) block; non-finite values become INVALID_FITNESS."""

    def __init__(self, fitness_batch):
        import time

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


def _apply_flat(operator, rows: np.ndarray, *others: np.ndarray, **kwargs) -> list[np.ndarray]:
    """Apply a gene-wise DEAP operator once to the concatenated genes of ``rows``, ``others``."""
    flats = [block.ravel().tolist() for block in (rows, *others)]
    operator(*flats, **kwargs)
    return [np.array(flat).reshape(rows.shape) for flat in flats]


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


def _run(fitness_batch, n_genes, settings, initial, progress) -> GAResult:
    import time

    from deap import base, tools
    from tqdm import tqdm

    started = time.perf_counter()
    creator = _creator()
    rng = np.random.default_rng(settings.seed)
    b = settings.bound
    size = settings.population
    elite = min(max(settings.elite, 0), size)
    toolbox = base.Toolbox()
    # Tournaments compare the fitnesses' weighted values, as DEAP's Fitness comparisons do,
    # as floats (in C) rather than through Fitness.__gt__ and __le__ (in Python).
    toolbox.register(
        "select", tools.selTournament, tournsize=settings.tournament, fit_attr="weighted"
    )
    if settings.crossover == "sbx":
        toolbox.register("mate", tools.cxSimulatedBinaryBounded, eta=settings.eta, low=-b, up=b)
    else:
        toolbox.register("mate", tools.cxBlend, alpha=settings.blend_alpha)
    # Which genes mutate (each with probability indpb, as mutGaussian draws it) is drawn
    # below with NumPy; DEAP's mutGaussian then adds the Gaussian to exactly those.
    indpb = min(1.0, 2.0 / n_genes)
    toolbox.register("mutate", tools.mutGaussian, mu=0.0, indpb=1.0)
    evaluate = _Evaluator(fitness_batch)

    start = np.clip(rng.normal(0.0, 1.0, (size, n_genes)), -b, b)
    if initial is not None:
        start[0] = np.clip(initial, -b, b)
    population = _Population(creator, start)
    population.set(start, evaluate(start))
    hall = tools.HallOfFame(max(settings.elite, 1), similar=np.array_equal)
    hall.update(population.individuals)
    logbook = tools.Logbook()
    logbook.header = ["gen", "nevals", "min", "median", "max"]

    middle = (size - 1) // 2, size // 2

    def record(gen, nevals):
        ordered = np.sort(population.values)  # min, median (as np.median) and max at once
        median = (ordered[middle[0]] + ordered[middle[1]]) / 2
        logbook.record(
            gen=gen,
            nevals=nevals,
            min=float(ordered[0]),
            median=float(median),
            max=float(ordered[-1]),
        )

    record(0, evaluate.evaluations)
    sigma_start, sigma_end = settings.mutation_sigma
    pairs = np.arange(size // 2)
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

        chosen = toolbox.select(population.individuals, size)
        index = np.fromiter((individual.slot for individual in chosen), dtype=np.intp, count=size)
        genes, values = population.genes[index], population.values[index]
        changed = np.zeros(size, bool)
        mates = pairs[rng.random(pairs.size) < settings.crossover_probability]
        if mates.size:
            first, second = 2 * mates, 2 * mates + 1
            genes[first], genes[second] = _apply_flat(toolbox.mate, genes[first], genes[second])
            changed[first] = changed[second] = True
        mutants = np.flatnonzero(rng.random(size) < settings.mutation_probability)
        rows, columns = np.nonzero(rng.random((mutants.size, n_genes)) < indpb)
        if rows.size:
            rows = mutants[rows]
            (genes[rows, columns],) = _apply_flat(toolbox.mutate, genes[rows, columns], sigma=sigma)
            changed[rows] = True
        np.clip(genes, -b, b, out=genes)
        nevals = int(changed.sum())
        values[changed] = evaluate(genes[changed])

        members = hall[:elite]
        if members:  # the elite replace the worst offspring
            worst = np.argsort(values, kind="stable")[size - len(members) :]
            genes[worst] = np.array(members)
            values[worst] = [member.fitness.values[0] for member in members]
        population.set(genes, values)
        # Only individuals better than the worst of a full hall can enter it.
        if len(hall) < hall.maxsize:
            hall.update(population.individuals)
        else:
            better = np.flatnonzero(values < hall[-1].fitness.values[0])
            hall.update([population.individuals[i] for i in better])
        record(generation, nevals)
        bar.update(1)
        if progress:
            bar.set_postfix(best=f"{hall[0].fitness.values[0]:.4g}", refresh=False)
    bar.close()
    return GAResult(
        np.array(hall[0]),
        float(hall[0].fitness.values[0]),
        generation,
        evaluate.evaluations,
        logbook,
        stopped_by,
        fitness_s=evaluate.seconds,
        elapsed_s=time.perf_counter() - started,
    )
