"""Identification figures: the GA per generation, the least-squares stage, the accuracy.

On the simulated UR5 of ``study simulate --truth offsets --seed SEED`` (D-H offsets drawn by
``make_truth(robot, "offsets", rng)``, 50 poses, 0.02 mm noise per axis):

1. GA time per generation (population 200, the identifiable genes, 300 generations, the
   real batched fitness), split into the fitness and everything else (DEAP's selection,
   crossover, mutation, the hall of fame, the logbook: the "overhead"), for
   :func:`study.calibration.run_ga` with its blend and its SBX crossover, beside the GA as it was
   before (``reference_run_ga`` below: a deep copy of every selected individual and
   DEAP's operators called per pair and per mutant, SBX). Best of ``--repeats``.
2. Fitness evaluations per second (individuals; positions = individuals x poses).
3. The least-squares stage (``calibrate(method="lm")``'s ``lm_s``, and the identifiability
   check before it) for 50 and 5 000 poses, beside a straightforward reference in the same
   process: Pinocchio FK in a Python loop, a finite-difference Jacobian,
   ``scipy.optimize.least_squares`` over all 24 offsets.
4. Accuracy of ``ga+lm``, ``ga`` and ``lm``: RMS of |truth - calibrated| over 500 fresh
   noise-free configurations, and RMS over 500 noisy held-out measured rows (floor
   sqrt(3) sigma = 0.035 mm); "before" is the nominal model.

Usage:
    python benchmarks/bench_identify.py [--seed 0] [--repeats 3] [--skip-reference]
"""

# ruff: noqa: I001
from __future__ import annotations

import argparse
import copy
import dataclasses
import math
import os
import platform
import random
import time

import study  # before NumPy: the package may set the process' BLAS thread policy
import numpy as np

from study import load_robot
from study.simulation import MeasuringDevice, make_truth
from study.calibration import INVALID_FITNESS, GASettings, run_ga
from study.calibration._ga import _creator
from study.calibration import CalibrationSettings, calibrate, check_identifiable
from study.measurements import Measurements
from study.models import Parameterization

from reference_calibration import reference_fit

NOISE_M = 2e-5
POSES = 50
HELD_OUT = 500
TARGET_OVERHEAD_MS = 1.5
TARGET_GA_LM_MM = 0.03
TARGET_GA_MM = 0.1
TARGET_GA_S = 2.0
REFERENCE = "before: per-pair DEAP, deep copies, SBX"


# --- the cell ------------------------------------------------------------------------
def simulate(robot, poses: int, seed: int):
    """As ``study simulate --truth offsets --seed SEED``: truth, measurements."""
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)]
    truth = make_truth(robot, "offsets", streams[0])
    q = robot.sample_configurations(poses, streams[1])
    positions, _, _ = MeasuringDevice(noise_m=NOISE_M).measure(truth.tool_pose(q), streams[2])
    return truth, Measurements.from_arrays(q, positions, source="<bench>")


def held_out(robot, truth, seed: int):
    """500 fresh configurations: their true positions and noisy measurements of them."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 7]))
    q = robot.sample_configurations(HELD_OUT, rng)
    exact = truth.tool_position(q)
    return q, exact, exact + rng.normal(0.0, NOISE_M, exact.shape)


def rms_mm(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1)))) * 1e3


# --- the GA as it was ----------------------------------------------------------------
def reference_run_ga(fitness_batch, n_genes: int, settings: GASettings):
    """The GA loop before NumPy-backed individuals (kept here as the baseline), SBX."""
    from deap import base, tools

    creator = _creator()
    random.seed(settings.seed)
    rng = np.random.default_rng(settings.seed)
    b = settings.bound
    toolbox = base.Toolbox()
    toolbox.register("select", tools.selTournament, tournsize=settings.tournament)
    toolbox.register("mate", tools.cxSimulatedBinaryBounded, eta=settings.eta, low=-b, up=b)

    def assign(individuals):
        if not individuals:
            return 0
        values = np.asarray(fitness_batch(np.array(individuals)), dtype=float)
        values = np.where(np.isfinite(values), values, INVALID_FITNESS)
        for individual, value in zip(individuals, values, strict=True):
            individual.fitness.values = (float(value),)
        return len(individuals)

    start = np.clip(rng.normal(0.0, 1.0, (settings.population, n_genes)), -b, b)
    population = [creator.StudyIndividual(row) for row in start]
    assign(population)
    hall = tools.HallOfFame(max(settings.elite, 1), similar=np.array_equal)
    hall.update(population)
    logbook = tools.Logbook()
    sigma_start, sigma_end = settings.mutation_sigma
    for generation in range(1, settings.generations + 1):
        sigma = sigma_start * (sigma_end / sigma_start) ** (generation / settings.generations)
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
        assign([ind for ind in offspring if not ind.fitness.valid])
        offspring.sort(key=lambda ind: ind.fitness.values[0])
        elite = [copy.deepcopy(ind) for ind in hall[: settings.elite]]
        offspring[len(offspring) - settings.elite :] = elite
        population[:] = offspring
        hall.update(population)
        values = np.array([ind.fitness.values[0] for ind in population])
        logbook.record(gen=generation, min=float(values.min()), median=float(np.median(values)))
    return np.array(hall[0]), float(hall[0].fitness.values[0]), settings.generations


class Timed:
    """A fitness function that adds up the wall and CPU time spent in it."""

    def __init__(self, function):
        self.function, self.wall, self.cpu = function, 0.0, 0.0

    def __call__(self, z):
        wall, cpu = time.perf_counter(), time.process_time()
        out = self.function(z)
        self.wall += time.perf_counter() - wall
        self.cpu += time.process_time() - cpu
        return out


def ga_fitness(model, q, measured, sigma, index):
    """The ``absolute`` GA fitness of :mod:`study.identify`: RMS position error, mm."""
    positions_of = model.batch(q)

    def fitness(z):
        x = np.zeros((z.shape[0], model.n))
        x[:, index] = z * sigma[index]
        error = positions_of(x) - measured[None]
        return np.sqrt(np.mean(np.sum(error**2, axis=2), axis=1)) * 1e3

    return fitness


def time_ga(run, fitness, n_genes, settings, repeats):
    """Best of ``repeats`` (by overhead CPU time), per generation in ms.

    Returns a dict: wall and CPU time of a whole generation, of its fitness, and the
    overhead (the rest); and the best fitness reached. CPU time (``time.process_time``) is
    what the generation costs whatever else runs on the machine; wall time waits for it.
    """
    best = None
    for _ in range(repeats):
        timed = Timed(fitness)
        wall, cpu = time.perf_counter(), time.process_time()
        generations, best_fitness = run(timed, n_genes, settings)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        per = 1e3 / generations
        row = {
            "wall": wall * per,
            "wall_fitness": timed.wall * per,
            "wall_overhead": (wall - timed.wall) * per,
            "cpu": cpu * per,
            "cpu_fitness": timed.cpu * per,
            "cpu_overhead": (cpu - timed.cpu) * per,
            "best": best_fitness,
        }
        if best is None or row["cpu_overhead"] < best["cpu_overhead"]:
            best = row
    return best


# --- the least-squares reference -----------------------------------------------------
def reference_least_squares(robot, q, measured):
    """The reference fit (``reference_calibration.py``), timed: (seconds, training RMS mm)."""
    start = time.perf_counter()
    result, positions = reference_fit(robot, q, measured)
    seconds = time.perf_counter() - start
    print(f"    (reference: {len(q)} poses, {result.nfev} evaluations, {result.njev} Jacobians)")
    return seconds, rms_mm(positions(result.x), measured)


def ga_section(fitness, n_genes, seed, repeats, reference, rows):
    ga = GASettings(population=200, generations=300, seed=seed)

    def run(f, n, s):
        result = run_ga(f, n, s, progress=False)
        return result.generations, result.best_fitness

    def run_reference(f, n, s):
        _, best, generations = reference_run_ga(f, n, s)
        return generations, best

    timings = {
        "run_ga, blend (default)": time_ga(run, fitness, n_genes, ga, repeats),
        "run_ga, SBX": time_ga(
            run, fitness, n_genes, dataclasses.replace(ga, crossover="sbx"), repeats
        ),
    }
    if reference:
        timings[REFERENCE] = time_ga(run_reference, fitness, n_genes, ga, repeats)
    print(
        f"\nGA per generation, ms (population {ga.population}, {n_genes} genes, "
        f"{ga.generations} generations, best of {repeats})"
    )
    print(
        f"{'GA':<42}{'CPU: total':>11}{'fitness':>8}{'overhead':>9}"
        f"{'wall: total':>13}{'fitness':>8}{'overhead':>9}{'best mm':>9}"
    )
    for name, t in timings.items():
        print(
            f"{name:<42}{t['cpu']:>11.3f}{t['cpu_fitness']:>8.3f}{t['cpu_overhead']:>9.3f}"
            f"{t['wall']:>13.3f}{t['wall_fitness']:>8.3f}{t['wall_overhead']:>9.3f}"
            f"{t['best']:>9.4f}"
        )
    new, sbx, before = (
        timings["run_ga, blend (default)"],
        timings["run_ga, SBX"],
        timings.get(REFERENCE),
    )
    value = f"{new['cpu_overhead']:.3f} ms CPU, {new['wall_overhead']:.3f} ms wall"
    if before:
        value += f" (before: {before['cpu_overhead']:.2f} ms CPU)"
    met = new["cpu_overhead"] <= TARGET_OVERHEAD_MS
    rows.append(
        ("GA overhead / generation, P=200, blend", value, f"<= {TARGET_OVERHEAD_MS} ms", met)
    )
    value = f"{sbx['cpu_overhead']:.3f} ms CPU, {sbx['wall_overhead']:.3f} ms wall"
    rows.append(("GA overhead / generation, P=200, SBX", value, "", None))

    population = np.random.default_rng(0).normal(size=(200, n_genes))
    fitness(population)
    best = float("inf")
    for _ in range(20):
        start = time.process_time()
        for _ in range(10):
            fitness(population)
        best = min(best, (time.process_time() - start) / 10)
    value = f"{200 / best:,.0f} /s ({200 * POSES / best / 1e6:.1f} M positions/s, CPU)"
    rows.append(("fitness evaluations per second", value, "", None))


def least_squares_section(robot, seed, reference, rows):
    print(
        "\nleast-squares stage: calibrate(method='lm', soft_l1) timing_s; "
        "reference: Pinocchio loop, finite differences, 24 offsets"
    )
    for poses in (50, 5000):
        _, m = simulate(robot, poses, seed)
        result = calibrate(robot, m, CalibrationSettings(method="lm"), progress=False)
        t = result.timing_s
        value = f"{t['lm_s']:.3f} s (+ identifiability {t['identifiability_s']:.3f} s)"
        if reference:
            seconds, train = reference_least_squares(robot, m.q, m.positions_m)
            value += f"; reference {seconds:.2f} s"
        print(f"  {poses:>5} poses: {value}")
        rows.append((f"least-squares stage, {poses} poses", value, "", None))


def accuracy_section(robot, measurements, truth, seed, rows):
    q_fresh, exact, noisy = held_out(robot, truth, seed)
    floor = math.sqrt(3) * NOISE_M * 1e3
    nominal = robot.tool_position(q_fresh)
    before = rms_mm(nominal, exact)
    print(
        f"\naccuracy, mm: RMS over {HELD_OUT} fresh configurations of |truth - calibrated| "
        f"(noise-free) and of |measured - calibrated| (noisy, floor {floor:.4f})"
    )
    print(f"  before (nominal)  noise-free {before:.4f}  noisy {rms_mm(nominal, noisy):.4f}")
    for method in ("ga+lm", "ga", "lm"):
        settings = CalibrationSettings(method=method, seed=seed)
        result = calibrate(robot, measurements, settings, progress=False)
        calibrated = robot.tool_position(q_fresh, model=result.model.pinocchio_model(result.x))
        fresh, noisy_rms = rms_mm(calibrated, exact), rms_mm(calibrated, noisy)
        ga_s = result.timing_s.get("ga_s", 0.0)
        line = (
            f"  {method:<17} noise-free {fresh:.4f}  noisy {noisy_rms:.4f}  "
            f"training {result.residuals['train']['after']['rms_mm']:.4f}"
        )
        if result.ga is not None:
            line += (
                f"; GA {ga_s:.3f} s, {result.ga.generations} generations ({result.ga.stopped_by})"
            )
        print(line + f"; calibrate {sum(result.timing_s.values()):.3f} s")
        if method == "ga+lm":
            rows.append(
                (
                    "ga+lm held-out RMS, noise-free",
                    f"{fresh:.4f} mm (before {before:.3f})",
                    f"<= {TARGET_GA_LM_MM} mm",
                    fresh <= TARGET_GA_LM_MM,
                )
            )
            rows.append(
                (
                    "ga+lm held-out RMS, noisy rows",
                    f"{noisy_rms:.4f} mm (floor {floor:.4f})",
                    "",
                    None,
                )
            )
        if method == "ga":
            met = fresh <= TARGET_GA_MM and ga_s <= TARGET_GA_S
            rows.append(
                (
                    "ga held-out RMS, noise-free",
                    f"{fresh:.4f} mm, GA {ga_s:.2f} s",
                    f"<= {TARGET_GA_MM} mm in {TARGET_GA_S:g} s",
                    met,
                )
            )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=0, help="the cell's seed (as study simulate)")
    parser.add_argument("--repeats", type=int, default=3, help="GA timings kept: the best")
    parser.add_argument("--skip-reference", action="store_true", help="no baseline runs")
    args = parser.parse_args(argv)

    robot = load_robot("ur5")
    truth, measurements = simulate(robot, POSES, args.seed)
    model = Parameterization(robot, "dh")
    settings = CalibrationSettings()
    index = check_identifiable(model, measurements.q, "bench").identifiable
    sigma = model.prior_sigma(
        settings.prior_length_mm * 1e-3, math.radians(settings.prior_angle_deg)
    )
    fitness = ga_fitness(model, measurements.q, measurements.positions_m, sigma, index)
    blas = {k: v for k, v in os.environ.items() if k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    print(
        f"UR5, {POSES} poses, noise {NOISE_M * 1e3:g} mm, truth 'offsets' (seed {args.seed}), "
        f"{len(index)} identifiable genes"
    )
    print(
        f"{platform.machine()}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} "
        f"at start; BLAS variables {blas or 'unset'}; study from {os.path.dirname(study.__file__)}"
    )
    rows: list = []
    ga_section(fitness, len(index), args.seed, args.repeats, not args.skip_reference, rows)
    least_squares_section(robot, args.seed, not args.skip_reference, rows)
    accuracy_section(robot, measurements, truth, args.seed, rows)
    print(f"\nload average at the end {os.getloadavg()[0]:.1f}")
    print(f"\n{'figure':<40} {'measured':<56} {'target':<18} met")
    for name, value, target, met in rows:
        mark = "" if met is None else ("yes" if met else "NO")
        print(f"{name:<40} {value:<56} {target:<18} {mark}")


if __name__ == "__main__":
    main()
