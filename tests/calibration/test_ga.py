"""study.ga: the DEAP genetic algorithm on NumPy-backed individuals.

Seeded determinism, the three stops, non-finite fitness values, elitism, and sanity on
the sphere and Rosenbrock functions. Nothing here depends on time (the timing test runs
on a fake clock).
"""

from __future__ import annotations

import dataclasses
import random
import threading

import numpy as np
import pytest

from study.calibration import INVALID_FITNESS, GAResult, GASettings, run_ga


def sphere(z: np.ndarray) -> np.ndarray:
    return np.sum((z - 0.5) ** 2, axis=1)


def rosenbrock(z: np.ndarray) -> np.ndarray:
    return np.sum(100.0 * (z[:, 1:] - z[:, :-1] ** 2) ** 2 + (1.0 - z[:, :-1]) ** 2, axis=1)


SMALL = GASettings(population=60, generations=60, seed=3)


@pytest.mark.parametrize("crossover", ["blend", "sbx"])
def test_same_seed_same_result(crossover):
    settings = dataclasses.replace(SMALL, crossover=crossover)
    first, second = (run_ga(sphere, 5, settings, progress=False) for _ in range(2))
    np.testing.assert_array_equal(first.best, second.best)
    assert first.best_fitness == second.best_fitness
    assert first.logbook_csv() == second.logbook_csv()
    assert first.evaluations == second.evaluations
    other = run_ga(sphere, 5, dataclasses.replace(settings, seed=4), progress=False)
    assert other.logbook_csv() != first.logbook_csv()


def test_result_is_independent_of_the_progress_bar():
    quiet = run_ga(sphere, 4, SMALL, progress=False)
    shown = run_ga(sphere, 4, SMALL, progress=True)
    np.testing.assert_array_equal(quiet.best, shown.best)


@pytest.mark.parametrize("crossover", ["blend", "sbx"])
def test_sphere_and_rosenbrock(crossover):
    settings = GASettings(population=100, generations=150, seed=1, crossover=crossover)
    result = run_ga(sphere, 6, settings, progress=False)
    assert isinstance(result, GAResult)
    assert result.best.shape == (6,)
    assert result.best_fitness < 1e-3
    np.testing.assert_allclose(result.best, 0.5, atol=0.03)
    assert result.best_fitness == pytest.approx(float(sphere(result.best[None])[0]))
    rosen = run_ga(rosenbrock, 2, dataclasses.replace(settings, generations=300), progress=False)
    assert rosen.best_fitness < 1e-3  # the banana valley, minimum 0 at (1, 1)
    np.testing.assert_allclose(rosen.best, 1.0, atol=0.05)


def test_stays_in_the_box():
    seen = []

    def record(z):
        seen.append(z.copy())
        return 1.0 + np.sum(2.0 - z, axis=1)  # pushes every gene to the upper bound

    result = run_ga(
        record, 3, GASettings(population=40, generations=40, bound=2.0, seed=0), progress=False
    )
    genes = np.concatenate(seen)
    assert genes.min() >= -2.0 and genes.max() <= 2.0
    np.testing.assert_allclose(result.best, 2.0, atol=0.05)


def test_generation_stop():
    result = run_ga(sphere, 3, GASettings(population=30, generations=7, seed=0), progress=False)
    assert result.stopped_by == "generations"
    assert result.generations == 7
    assert [record["gen"] for record in result.logbook] == list(range(8))
    assert result.evaluations == sum(record["nevals"] for record in result.logbook)
    assert result.logbook[0]["nevals"] == 30


def test_threshold_stop():
    result = run_ga(
        sphere,
        3,
        GASettings(population=60, generations=300, threshold=1e-2, seed=0),
        progress=False,
    )
    assert result.stopped_by == "threshold"
    assert result.best_fitness <= 1e-2
    assert result.generations < 300
    assert result.logbook[-1]["min"] <= 1e-2 < result.logbook[-2]["min"]


def test_threshold_met_by_the_initial_individual():
    initial = np.full(3, 0.5)
    result = run_ga(
        sphere,
        3,
        GASettings(population=20, threshold=1e-12, seed=0),
        initial=initial,
        progress=False,
    )
    assert result.stopped_by == "threshold" and result.generations == 0
    np.testing.assert_array_equal(result.best, initial)


def test_stall_stop():
    result = run_ga(
        lambda z: np.ones(len(z)),
        3,
        GASettings(population=20, generations=100, stall=5, seed=0),
        progress=False,
    )
    assert result.stopped_by == "stall"
    assert result.generations == 5


def test_non_finite_fitness_does_not_stop_the_ga():
    calls = []

    def broken(z):
        calls.append(len(z))
        values = sphere(z)
        values[z[:, 0] < 0] = np.nan  # half the box is undefined
        values[z[:, 1] > 2.5] = np.inf
        return values

    result = run_ga(broken, 3, GASettings(population=60, generations=80, seed=2), progress=False)
    assert result.stopped_by == "generations" and result.generations == 80
    assert np.isfinite(result.best_fitness) and result.best_fitness < 1e-3
    assert result.logbook[0]["max"] == INVALID_FITNESS
    assert len(calls) == 81


def test_all_non_finite_fitness():
    result = run_ga(
        lambda z: np.full(len(z), np.nan),
        2,
        GASettings(population=10, generations=5, seed=0),
        progress=False,
    )
    assert result.best_fitness == INVALID_FITNESS
    assert result.generations == 5


@pytest.mark.parametrize("elite", [1, 2, 5])
def test_the_best_never_gets_worse(elite):
    rng = np.random.default_rng(0)
    shift = rng.normal(size=8)

    def noisy_landscape(z):
        return np.sum(np.abs(z - shift), axis=1) + np.sum(np.sin(5 * z) ** 2, axis=1)

    settings = GASettings(
        population=40, generations=60, elite=elite, mutation_sigma=(1.0, 0.5), seed=5
    )
    result = run_ga(noisy_landscape, 8, settings, progress=False)
    best = [record["min"] for record in result.logbook]
    assert all(later <= earlier for earlier, later in zip(best, best[1:], strict=False))
    assert result.best_fitness == best[-1]
    assert result.best_fitness == pytest.approx(float(noisy_landscape(result.best[None])[0]))


def test_fitness_batch_gets_whole_blocks():
    shapes = []

    def fitness(z):
        shapes.append(z.shape)
        return sphere(z)

    run_ga(fitness, 4, GASettings(population=50, generations=10, seed=0), progress=False)
    assert shapes[0] == (50, 4)
    assert len(shapes) == 11  # one batch call per generation
    assert all(rows <= 50 and width == 4 for rows, width in shapes)


def test_fitness_of_the_wrong_length_is_an_error():
    with pytest.raises(ValueError, match="returned 1 values for 10"):
        run_ga(lambda z: np.zeros(1), 2, GASettings(population=10, generations=2), progress=False)


def test_unknown_crossover():
    with pytest.raises(ValueError, match="crossover 'uniform'"):
        GASettings(crossover="uniform")


@pytest.mark.parametrize(
    "sigma", [(0.0, 0.005), (0.5, -1.0), (0.5, float("nan")), (0.5,), (0.5, 0.1, 0.01), 0.5]
)
def test_mutation_sigma_must_be_two_positive_numbers(sigma):
    with pytest.raises(ValueError, match="mutation_sigma"):
        GASettings(mutation_sigma=sigma)


def test_mutation_sigma_may_be_a_list():
    assert GASettings(mutation_sigma=[1.0, 0.5]).mutation_sigma == [1.0, 0.5]


def test_times_are_recorded(monkeypatch):
    """On a fake clock: every fitness batch takes 1 s, every other step 1 µs."""
    import time

    now = [0.0]

    def clock():
        now[0] += 1e-6
        return now[0]

    def slow_sphere(z):
        now[0] += 1.0
        return sphere(z)

    monkeypatch.setattr(time, "perf_counter", clock)
    result = run_ga(
        slow_sphere, 3, GASettings(population=20, generations=5, seed=0), progress=False
    )
    batches = result.generations + 1  # the first population, then one per generation
    assert result.fitness_s == pytest.approx(batches, abs=1e-3)
    assert batches < result.elapsed_s < batches + 0.1  # the GA's own work is the rest


@pytest.mark.parametrize(("population", "elite"), [(2, 2), (3, 5), (10, 0)])
def test_small_populations_and_elites(population, elite):
    settings = GASettings(population=population, generations=5, elite=elite, seed=0)
    result = run_ga(sphere, 2, settings, progress=False)
    assert result.generations == 5 and len(result.logbook) == 6
    # the best is one that was evaluated, and no worse than the first population's
    assert result.best_fitness == pytest.approx(float(sphere(result.best[None])[0]))
    assert result.best_fitness <= result.logbook[0]["min"]
    if elite:  # elitism keeps the best: the last generation holds it
        assert result.logbook[-1]["min"] == result.best_fitness


def test_other_threads_drawing_from_random_do_not_change_the_result():
    quiet = run_ga(sphere, 5, SMALL, progress=False)
    stop = threading.Event()

    def draw():
        while not stop.is_set():
            random.random()

    noisy = threading.Thread(target=draw)
    noisy.start()
    try:
        busy = run_ga(sphere, 5, SMALL, progress=False)
    finally:
        stop.set()
        noisy.join()
    assert busy.logbook_csv() == quiet.logbook_csv()


def test_the_global_random_state_is_left_alone():
    random.seed(123)
    expected = random.Random(123).random()
    run_ga(sphere, 3, SMALL, progress=False)
    assert random.random() == expected
