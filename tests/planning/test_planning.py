"""Planning: criteria checked against independent formulas, the searches, the order, the files,
and the predicted σ at A and B checked against a Monte-Carlo of actual calibrations."""

import itertools
import json

import numpy as np
import pytest
from scipy.stats import chi2

from study.calibration import CalibrationSettings, calibrate
from study.errors import ConfigError
from study.kinematics import load_robot, sample_feasible
from study.measurements import Measurements
from study.models import Parameterization
from study.planning import (
    DesignSpace,
    GASettings,
    costs_if_added,
    default_targets_q,
    distances,
    exchange,
    greedy,
    measuring_order,
    measuring_path_rad,
    nearest_neighbour,
    path_length,
    plan,
    random_design,
    run_ga,
    write_plan,
)
from study.simulation import MeasuringDevice, make_truth

NOISE_M = 2e-5
SMALL_GA = GASettings(population=12, accuracy_generations=4, front_generations=4)


@pytest.fixture(scope="module")
def robot():
    return load_robot("ur5")


@pytest.fixture(scope="module")
def model(robot):
    return Parameterization(robot, "complete")


@pytest.fixture(scope="module")
def space(robot, model):
    q = sample_feasible(robot, 600, np.random.default_rng(10))
    return DesignSpace(model, q, default_targets_q(robot), NOISE_M)


def test_targets_on_the_tool(robot, space):
    tool = robot.tool_pose(space.targets_q)
    assert np.allclose(tool[:, :3, 3], [[0.5155, 0.0, 0.1325], [0.4323, 0.2567, 0.1325]], atol=1e-9)
    assert np.allclose(tool[:, :3, 2], [0.0, 0.0, -1.0], atol=1e-9)


def test_predicted_sigma_against_plain_least_squares(model, space):
    """σ_t² = trace(J_t (J_IᵀJ_I)⁻¹ J_tᵀ) σ², on the unscaled Jacobian, by a QR solve."""
    chosen = np.arange(20)
    j = model.jacobians(space.candidates_q[chosen], np.zeros(model.n))[:, :, space.index]
    _, r = np.linalg.qr(j.reshape(-1, space.rank))
    jt = model.jacobians(space.targets_q, np.zeros(model.n))[:, :, space.index]
    half = np.linalg.solve(r.T, np.swapaxes(jt, 1, 2))  # R⁻ᵀ J_tᵀ, (T, r, 3)
    expected = NOISE_M * np.sqrt(np.sum(half**2, axis=(1, 2)))
    assert np.allclose(space.predicted_sigma_m(chosen), expected, rtol=1e-6)


def test_rank_deficient_set(space):
    values = space.criteria(np.arange(5))  # 15 rows for 25 parameters
    assert values["targets_mm"] == np.inf and values["o3_mm"] == 0.0
    assert values["d_optimal"] == -np.inf


def test_prior_cost_close_to_prior_free(space):
    """With a prior of 1 mm / 0.1° against 0.02 mm noise the prior barely moves the cost."""
    chosen = np.arange(30)
    exact = space.criteria(chosen)["targets_mm"] * 1e-3
    assert np.sqrt(space.cost(chosen)) == pytest.approx(exact, rel=1e-3)


@pytest.mark.parametrize("criterion", ["targets", "d-optimal", "o3"])
def test_rank_three_update_matches_recomputing(model, space, criterion):
    s = DesignSpace(model, space.candidates_q, space.targets_q, NOISE_M, criterion)
    chosen = np.arange(12)
    pool = np.arange(12, 40)
    fast = costs_if_added(s, s.information_of(chosen), pool)
    slow = s.cost(np.column_stack([np.tile(chosen, (len(pool), 1)), pool]))
    assert np.allclose(fast, slow, rtol=1e-9, atol=1e-12 * np.max(np.abs(slow)))


def test_searches_improve_in_order(space):
    n = 15
    chosen = greedy(space, n)
    better = exchange(space, chosen)
    rand = random_design(space, n, np.random.default_rng(0), 21)
    assert len(set(better.tolist())) == n
    assert space.cost(better) <= space.cost(chosen) < space.cost(rand)


def test_ga_at_least_as_good_as_its_seed(space):
    seed = exchange(space, greedy(space, 15))
    result = run_ga(space, 15, [seed], SMALL_GA)
    assert space.cost(result.best) <= space.cost(seed)
    assert all(len(set(s.tolist())) == 15 for s in result.front)
    assert np.all(np.diff(result.front_cost) >= 0) and np.all(np.diff(result.front_path_rad) <= 0)
    again = run_ga(space, 15, [seed], SMALL_GA)
    assert np.array_equal(result.front, again.front)


def _dominated(cost, path):
    """Per point: does another point beat it in one objective and match it in the other?"""
    cost, path = np.asarray(cost), np.asarray(path)
    no_worse = (cost[None, :] <= cost[:, None]) & (path[None, :] <= path[:, None])
    better = (cost[None, :] < cost[:, None]) | (path[None, :] < path[:, None])
    return np.any(no_worse & better, axis=1)


def test_ga_front_ranks_by_the_reported_path(space):
    """The GA's front paths are the measuring-order paths of its sets; none dominated; a spread."""
    seed = exchange(space, greedy(space, 15))
    result = run_ga(
        space, 15, [seed], GASettings(population=16, accuracy_generations=3, front_generations=8)
    )
    recomputed = [
        path_length(space.candidates_q[s][measuring_order(space.candidates_q[s])])
        for s in result.front
    ]
    assert np.array_equal(result.front_path_rad, recomputed)
    assert np.array_equal(result.front_cost, space.cost(result.front))
    assert not _dominated(result.front_cost, result.front_path_rad).any()
    # a GA that hands back its seed has a one-point front: this one trades accuracy for travel
    assert len(result.front) >= 3
    assert result.front_path_rad.min() < 0.9 * measuring_path_rad(space.candidates_q[np.sort(seed)])


def test_written_front_is_a_true_front(robot, tmp_path):
    """plan.json's front, as written: every point non-dominated in (criterion, path)."""
    result = plan(
        robot,
        12,
        candidates=400,
        seed=3,
        ga=GASettings(population=16, accuracy_generations=3, front_generations=8),
    )
    _, json_path = write_plan(result, tmp_path / "plan.csv")
    front = json.loads(json_path.read_text())["front"]
    assert len(front["value"]) >= 3
    assert not _dominated(front["value"], front["path_rad"]).any()
    ga = result.methods["ga"]
    assert min(front["path_rad"]) < ga["path_rad"]
    assert ga["targets_mm"] <= min(front["value"]) * (1 + 1e-3)  # the prior's fraction


def test_measuring_order_against_brute_force():
    q = np.random.default_rng(2).uniform(-np.pi, np.pi, (7, 6))
    distance = distances(q)
    order = measuring_order(q)
    assert sorted(order.tolist()) == list(range(7))
    shortest = min(path_length(q[list(p)]) for p in itertools.permutations(range(7)))
    nearest = min(path_length(q[nearest_neighbour(distance, s)]) for s in range(7))
    assert shortest - 1e-12 <= path_length(q[order]) <= nearest + 1e-12


def test_plan_and_its_files(robot, tmp_path):
    result = plan(robot, 12, candidates=400, seed=3, ga=SMALL_GA)
    m = result.methods
    assert m["ga"]["targets_mm"] <= m["greedy+exchange"]["targets_mm"] <= m["greedy"]["targets_mm"]
    assert sorted(m["ga"]["sigma_mm"]) == ["A", "B"]
    csv_path, json_path = write_plan(result, tmp_path / "plan.csv")
    rows = csv_path.read_text().splitlines()
    assert rows[0] == "q1,q2,q3,q4,q5,q6"
    assert np.array_equal(np.array([[float(v) for v in r.split(",")] for r in rows[1:]]), result.q)
    summary = json.loads(json_path.read_text())
    assert summary["methods"]["ga"]["sigma_mm"]["A"] == m["ga"]["sigma_mm"]["A"]
    again = plan(robot, 12, candidates=400, seed=3, ga=SMALL_GA)
    paths = write_plan(again, tmp_path / "again.csv")
    assert paths[0].read_bytes() == csv_path.read_bytes()
    assert paths[1].read_bytes() == json_path.read_bytes()


def test_plan_refuses(robot):
    with pytest.raises(ConfigError, match="criterion"):
        plan(robot, 12, criterion="a-optimal", candidates=50)
    with pytest.raises(ConfigError, match="at least 9 poses"):
        plan(robot, 5, candidates=100)


def test_planned_beats_fifty_random(space):
    """The issue's first-order check: 15 planned poses at least as good at A and B as 50 random."""
    planned = exchange(space, greedy(space, 15))
    rng = np.random.default_rng(1)
    random50 = [
        space.criteria(rng.choice(space.n_candidates, 50, replace=False))["targets_mm"]
        for _ in range(21)
    ]
    assert space.criteria(planned)["targets_mm"] <= np.median(random50)


#: Calibrations in the Monte-Carlo of the predicted σ, and its family-wise false-alarm rate.
MONTE_CARLO_RUNS = 60
MONTE_CARLO_ALPHA = 1e-3


def test_predicted_sigma_matches_monte_carlo(robot, model, space):
    """Calibrations at the planned poses: the mean of |e|²/σ² over the runs at A and B is 1.

    With the noise σ_n known (the design's), the error at a target is to first order
    N(0, Σ), σ² = trace Σ, so |e|²/σ² is Σ_k w_k χ²₁ with weights w_k = λ_k/trace Σ
    summing to 1: mean 1, variance 2·Σw² ≤ 2. The sum over R independent runs is at most
    as spread as χ²_R, whose quantiles bound its mean (conservatively, at these far
    tails), two-sided, Bonferroni over the two targets: fixed by R and α alone. With
    R = 60 that is about 0.5 to 1.8: σ × 2 puts the mean near 0.25, σ × 0.6 near 2.8.
    """
    planned = exchange(space, greedy(space, 15))
    q = space.candidates_q[planned]
    sigma = space.predicted_sigma_m(planned)  # (T,)
    truth = make_truth(robot, "offsets", np.random.default_rng(20))
    device = MeasuringDevice(noise_m=NOISE_M)
    settings = CalibrationSettings(method="lm", loss="linear")
    ratios = []
    for run in range(MONTE_CARLO_RUNS):
        positions, _, _ = device.measure(truth.tool_pose(q), np.random.default_rng(100 + run))
        result = calibrate(
            robot, Measurements.from_arrays(q, positions), settings, model, progress=False
        )
        error = model.positions(space.targets_q, result.x) - truth.tool_position(space.targets_q)
        ratios.append(np.sum(error**2, axis=1) / sigma**2)
    mean = np.mean(ratios, axis=0)  # per target, over the runs
    tail = MONTE_CARLO_ALPHA / (2 * mean.size)
    low, high = chi2.ppf([tail, 1 - tail], MONTE_CARLO_RUNS) / MONTE_CARLO_RUNS
    assert np.all((mean > low) & (mean < high)), (low, high, mean)
    assert np.max(np.sqrt(ratios)) < 5.0


def test_a_plan_saved_with_a_byte_order_mark_reads_like_the_measurement_files(tmp_path):
    from study.errors import MeasurementError
    from study.planning import read_plan

    path = tmp_path / "plan.csv"
    path.write_bytes(b"\xef\xbb\xbfq1,q2,q3,q4,q5,q6\n0,-1.5,0,-1.5,0,0\n")
    assert read_plan(path).tolist() == [[0.0, -1.5, 0.0, -1.5, 0.0, 0.0]]
    with pytest.raises(MeasurementError, match="no such file; expected a plan.csv"):
        read_plan(tmp_path / "missing.csv")
