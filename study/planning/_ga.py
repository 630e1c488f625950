"""The GA's natural job: choosing N of thousands of poses, for accuracy and for time (NSGA-II).

An individual is a set of N distinct candidate indices (a DEAP individual, a list). Two
objectives, both minimised: the design's cost (:meth:`DesignSpace.cost`, e.g. the
predicted mean squared error at the targets) and the measuring time, the joint-space
length of the poses' measuring order (:func:`._order.measuring_path_rad`, the path
``plan.json`` and the plot report). DEAP's
``selNSGA2`` keeps the parents and offspring that are best by non-domination and
crowding: a Pareto front of accuracy against time.

Operators keep N distinct poses:

* crossover: both children keep what the parents share and split the rest at random;
* exchange mutation: one to ``max_exchanges`` poses swapped for candidates not in the
  set, drawn half the time from a shortlist (the candidates best to add to the seed);
* local exchange (with probability ``local_probability``): one pose swapped for the
  shortlisted candidate that lowers the cost most (one step of Fedorov's exchange).

The population is seeded with the greedy and greedy+exchange sets (and mutants of them),
so the front's most accurate member is at least as good as greedy+exchange: the
boundaries of a front have infinite crowding distance and NSGA-II never drops them.
DEAP's ``creator`` classes are made on first use. The seed feeds the operators'
``random.Random``, the only stream the GA draws from (NumPy draws nothing here), so the
same seed gives the same sets whatever else uses the module ``random``.

Example:
    >>> import numpy as np
    >>> from study.kinematics import load_robot, sample_feasible
    >>> from study.models import Parameterization
    >>> from study.planning import DesignSpace, default_targets_q, exchange, greedy
    >>> robot = load_robot("ur5")
    >>> q = sample_feasible(robot, 300, np.random.default_rng(0))
    >>> space = DesignSpace(Parameterization(robot, "complete"), q, default_targets_q(robot))
    >>> seed = exchange(space, greedy(space, 12))
    >>> result = run_ga(space, 12, [seed], GASettings(population=16, accuracy_generations=3, front_generations=3, seed=1))
    >>> bool(space.cost(result.best) <= space.cost(seed)), len(set(result.best.tolist()))
    (True, 12)
"""

from __future__ import annotations

import random
from dataclasses import dataclass

import numpy as np

from ._greedy import costs_if_added
from ._order import measuring_path_rad


@dataclass(frozen=True)
class GASettings:
    """Settings of the planning GA.

    Attributes:
        population: individuals kept (NSGA-II's mu), also the offspring per generation.
        accuracy_generations: generations selecting on the cost alone (first).
        front_generations: NSGA-II generations (then), for the front of cost and time.
        crossover_probability: per pair of parents.
        mutation_probability: per offspring, an exchange mutation.
        local_probability: per offspring, a local (best) exchange.
        max_exchanges: the most poses one exchange mutation swaps.
        shortlist: candidates the guided and local exchanges draw from.
        seed: feeds the operators' ``random.Random``.
    """

    population: int = 40
    accuracy_generations: int = 40
    front_generations: int = 30
    crossover_probability: float = 0.7
    mutation_probability: float = 0.6
    local_probability: float = 0.15
    max_exchanges: int = 2
    shortlist: int = 128
    seed: int = 0


@dataclass(frozen=True)
class GAResult:
    """The GA's answer.

    Attributes:
        best: shape (N,), the most accurate set (lowest cost) found.
        front: shape (F, N), the Pareto front's sets, by increasing cost.
        front_cost: shape (F,), their costs.
        front_path_rad: shape (F,), their measuring-order path lengths, rad
            (:func:`study.planning.measuring_path_rad`).
        history: the lowest cost after each generation, shape (generations + 1,).
    """

    best: np.ndarray
    front: np.ndarray
    front_cost: np.ndarray
    front_path_rad: np.ndarray
    history: np.ndarray


def _creator():
    from deap import base, creator

    if not hasattr(creator, "PlanFitness"):
        creator.create("PlanFitness", base.Fitness, weights=(-1.0, -1.0))
        creator.create("PlanIndividual", list, fitness=creator.PlanFitness)
    return creator


class _Operators:
    """Crossover and mutations on sets of candidate indices, with their own random stream."""

    def __init__(self, space, n: int, shortlist: np.ndarray, settings: GASettings):
        self.space, self.n, self.settings = space, n, settings
        self.shortlist = [int(i) for i in shortlist]
        self.random = random.Random(settings.seed)

    def crossover(self, first: list, second: list) -> tuple[list, list]:
        common = set(first) & set(second)
        rest = sorted((set(first) | set(second)) - common)
        self.random.shuffle(rest)
        half = self.n - len(common)
        shared = sorted(common)
        return shared + rest[:half], shared + rest[half:]

    def _outsider(self, members: set) -> int:
        pool = self.shortlist if self.random.random() < 0.5 else None
        while True:
            pick = (
                self.random.choice(pool) if pool else self.random.randrange(self.space.n_candidates)
            )
            if pick not in members:
                return pick

    def mutate(self, individual: list) -> list:
        members = set(individual)
        for _ in range(self.random.randint(1, self.settings.max_exchanges)):
            slot = self.random.randrange(self.n)
            incoming = self._outsider(members)
            members.discard(individual[slot])
            members.add(incoming)
            individual[slot] = incoming
        return individual

    def local_exchange(self, individual: list) -> list:
        slot = self.random.randrange(self.n)
        pool = np.array([i for i in self.shortlist if i not in set(individual)], int)
        if pool.size:
            without = (
                self.space.information_of(np.array(individual, int))
                - self.space.information[individual[slot]]
            )
            costs = costs_if_added(self.space, without, pool)
            if costs.min() < self.space.cost_of_information(
                without + self.space.information[individual[slot]]
            ):
                individual[slot] = int(pool[int(np.argmin(costs))])
        return individual


def _evaluate(space, individuals: list, paths: dict) -> None:
    """Set both objectives of the individuals lacking a valid fitness, in one batch.

    ``paths`` caches each set's path length (sorted indices -> rad) over the run.
    """
    todo = [ind for ind in individuals if not ind.fitness.valid]
    if not todo:
        return
    cost = space.cost(np.array(todo, int))
    for ind, value in zip(todo, cost, strict=True):
        key = tuple(sorted(ind))
        if key not in paths:
            paths[key] = measuring_path_rad(space.candidates_q[list(key)], space.n_joints)
        ind.fitness.values = (float(value), paths[key])


def _tournament(rng: random.Random, population: list, k: int) -> list:
    """Binary tournaments on (front rank, crowding distance), as NSGA-II's selection."""
    chosen = []
    for _ in range(k):
        a, b = rng.sample(population, 2)
        key_a, key_b = (a.rank, -a.crowding), (b.rank, -b.crowding)
        chosen.append(a if key_a <= key_b else b)
    return chosen


def _ranked(population: list) -> None:
    """Give each individual its front rank and crowding distance (DEAP's NSGA-II tools)."""
    from deap import tools

    for rank, front in enumerate(tools.sortNondominated(population, len(population))):
        tools.emo.assignCrowdingDist(front)
        for ind in front:
            ind.rank, ind.crowding = rank, ind.fitness.crowding_dist


def _start(creator, ops: _Operators, seeds: list, settings: GASettings) -> list:
    """The first population: the seeds, mutants of them, and random sets."""
    population = [creator.PlanIndividual([int(i) for i in s]) for s in seeds]
    while len(population) < settings.population:
        if len(population) % 2:
            base = ops.random.choice(seeds)
            population.append(creator.PlanIndividual(ops.mutate([int(i) for i in base])))
        else:
            picks = ops.random.sample(range(ops.space.n_candidates), ops.n)
            population.append(creator.PlanIndividual(picks))
    return population


def _offspring(creator, ops: _Operators, parents: list, settings: GASettings) -> list:
    """Copies of the parents, crossed in pairs, mutated and locally exchanged."""
    children = [creator.PlanIndividual(list(p)) for p in parents]
    for first, second in zip(children[::2], children[1::2], strict=False):
        if ops.random.random() < settings.crossover_probability:
            first[:], second[:] = ops.crossover(first, second)
    for child in children:
        if ops.random.random() < settings.mutation_probability:
            ops.mutate(child)
        if ops.random.random() < settings.local_probability:
            ops.local_exchange(child)
    return children


def _by_cost(population: list, mu: int) -> list:
    """The mu distinct sets of lowest cost (an elitist truncation on accuracy alone)."""
    unique = {tuple(sorted(ind)): ind for ind in population}
    return sorted(unique.values(), key=lambda ind: ind.fitness.values[0])[:mu]


def _accuracy_phase(creator, space, ops, population, settings, history, paths) -> list:
    """Generations selecting on the cost alone: tournaments of 2, parents and offspring pooled."""
    for _ in range(settings.accuracy_generations):
        parents = [
            min(ops.random.sample(population, 2), key=lambda i: i.fitness.values[0])
            for _ in population
        ]
        offspring = _offspring(creator, ops, parents, settings)
        _evaluate(space, offspring, paths)
        population = _by_cost(population + offspring, settings.population)
        history.append(population[0].fitness.values[0])
    return population


def run_ga(space, n: int, seeds: list, settings: GASettings = GASettings()) -> GAResult:
    """The accuracy phase, then NSGA-II, over sets of n candidate indices seeded with ``seeds``.

    Returns:
        A :class:`GAResult`.
    """
    from deap import tools

    creator = _creator()
    best_seed = min(seeds, key=lambda s: float(space.cost(np.asarray(s, int))))
    pool = np.setdiff1d(np.arange(space.n_candidates), best_seed)
    added = costs_if_added(space, space.information_of(np.asarray(best_seed, int)), pool)
    shortlist = pool[np.argsort(added, kind="stable")[: settings.shortlist]]
    ops = _Operators(space, n, shortlist, settings)
    population = _start(creator, ops, seeds, settings)
    paths: dict = {}
    _evaluate(space, population, paths)
    history = [min(ind.fitness.values[0] for ind in population)]
    population = _accuracy_phase(creator, space, ops, population, settings, history, paths)
    population = tools.selNSGA2(population, settings.population)
    for _ in range(settings.front_generations):
        _ranked(population)
        parents = _tournament(ops.random, population, settings.population)
        offspring = _offspring(creator, ops, parents, settings)
        _evaluate(space, offspring, paths)
        population = tools.selNSGA2(population + offspring, settings.population)
        history.append(min(ind.fitness.values[0] for ind in population))
    front = tools.sortNondominated(population, len(population), True)[0]
    unique = {tuple(sorted(ind)): ind.fitness.values for ind in front}
    ordered = sorted(unique.items(), key=lambda item: item[1])
    sets = np.array([key for key, _ in ordered], int)
    values = np.array([value for _, value in ordered])
    return GAResult(sets[0], sets, values[:, 0], values[:, 1], np.array(history))
