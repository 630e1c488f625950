"""The GA's batched operators against DEAP's own: the same results from the same draws.

``select_tournament``, ``blend`` and ``mutate_gaussian`` (study.calibration._deap) apply
DEAP's ``selTournament``, ``cxBlend`` and ``mutGaussian`` to a whole population in NumPy.
Each test runs DEAP's operator on a ``random`` that serves the very draws the batched one
used (DEAP's modules call the module ``random``; it is swapped for the test) and asks
for the same numbers, bit for bit. The GA's choice of which genes mutate is checked
against ``mutGaussian``'s own draw by a frequency test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from deap import tools

from study.calibration._deap import (
    _creator,
    _deap_random,
    blend,
    mutate_gaussian,
    select_tournament,
)


class Served:
    """A stand-in for the module ``random`` that serves given draws, in order."""

    def __init__(self, uniform=(), indices=(), normal=()):
        self.uniform, self.indices, self.normal = iter(uniform), iter(indices), iter(normal)

    def random(self) -> float:
        return float(next(self.uniform))

    def choice(self, seq):
        return seq[int(next(self.indices))]

    def gauss(self, mu: float, sigma: float) -> float:
        # what random.gauss returns for its standard normal z (CPython's Random.gauss)
        return mu + float(next(self.normal)) * sigma


@pytest.fixture
def serve(monkeypatch):
    """Make DEAP's operator modules draw from a :class:`Served` stream."""

    def install(stream: Served) -> None:
        for module in (tools.selection, tools.crossover, tools.mutation):
            monkeypatch.setattr(module, "random", stream)

    return install


def individuals(values: np.ndarray) -> list:
    """DEAP individuals (the GA's classes) with these minimised fitness values."""
    made = _creator()
    out = []
    for value in values:
        individual = made.StudyIndividual(np.zeros(2))
        individual.fitness = made.StudyFitness((float(value),))
        out.append(individual)
    return out


@pytest.mark.parametrize("tournsize", [1, 2, 3, 7])
def test_tournament_picks_what_deaps_picks(serve, tournsize):
    rng = np.random.default_rng(tournsize)
    values = rng.integers(0, 6, 40).astype(float)  # many ties: the first lowest must win
    k = 300
    chosen = select_tournament(values, k, tournsize, np.random.default_rng(11))
    aspirants = np.random.default_rng(11).integers(0, len(values), size=(k, tournsize))
    population = individuals(values)
    serve(Served(indices=aspirants.ravel()))
    deap = tools.selTournament(population, k, tournsize)  # compares DEAP Fitness objects
    slot = {id(p): i for i, p in enumerate(population)}
    np.testing.assert_array_equal(chosen, [slot[id(d)] for d in deap])
    assert len(set(chosen.tolist())) > 5  # not a degenerate draw


@pytest.mark.parametrize("alpha", [0.0, 0.5, 1.3])
def test_blend_is_cxblend(serve, alpha):
    rng = np.random.default_rng(2)
    first, second = rng.normal(size=(2, 25, 7))
    uniform = rng.random((25, 7))
    one, two = blend(first, second, alpha, uniform)
    serve(Served(uniform=uniform.ravel()))
    for row in range(25):
        a, b = first[row].tolist(), second[row].tolist()
        tools.cxBlend(a, b, alpha)
        np.testing.assert_array_equal(one[row], a)
        np.testing.assert_array_equal(two[row], b)


def test_mutation_is_mutgaussian_on_the_genes_drawn(serve):
    rng = np.random.default_rng(3)
    genes, normal = rng.normal(size=(2, 500))
    mutated = mutate_gaussian(genes, 0.25, 0.3, normal)
    serve(Served(uniform=np.zeros(500), normal=normal))  # random() = 0 < indpb: every gene
    expected = genes.tolist()
    tools.mutGaussian(expected, mu=0.25, sigma=0.3, indpb=1.0)
    np.testing.assert_array_equal(mutated, expected)


def test_the_genes_that_mutate_are_drawn_as_mutgaussian_draws_them():
    """Each gene of a mutant with probability indpb: the GA's draw and DEAP's, counted.

    Over m genes the fraction drawn has standard error sqrt(p (1 - p) / m); both counts
    must lie within 4 of them of indpb, and the changes' spread within 4 standard errors
    (sigma / sqrt(2 k)) of sigma.
    """
    n, mutants, sigma = 19, 4000, 0.5
    indpb = 2.0 / n
    rng = np.random.default_rng(5)
    drawn = rng.random((mutants, n)) < indpb  # as _ga._offspring draws them
    ours = np.zeros((mutants, n))
    ours[drawn] = mutate_gaussian(ours[drawn], 0.0, sigma, rng.standard_normal(drawn.sum()))
    with _deap_random(5):
        deap = np.array([tools.mutGaussian([0.0] * n, 0.0, sigma, indpb)[0] for _ in range(mutants)])  # fmt: skip
    m = mutants * n
    se = math.sqrt(indpb * (1 - indpb) / m)
    for changes in (ours, deap):
        moved = changes[changes != 0.0]
        assert abs(moved.size / m - indpb) < 4 * se, (moved.size / m, indpb, se)
        assert abs(moved.std() - sigma) < 4 * sigma / math.sqrt(2 * moved.size)
