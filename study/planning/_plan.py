"""Plan a measurement: N feasible poses chosen for the accuracy they buy at the targets.

:func:`plan` draws feasible candidates (:func:`study.kinematics.sample_feasible`), reduces
the model to what they can identify (:class:`DesignSpace`), and chooses N of them four
ways: at random (the median of 21 draws), greedily, greedily then by Fedorov exchange, and
by the GA (seeded with those and with two exchanges from random starts; it then runs
NSGA-II for a front of accuracy against measuring time). Every method's set is put in a
measuring order and judged by every criterion, prior-free.

Example:
    >>> from study.kinematics import load_robot
    >>> result = plan(load_robot("ur5"), 12, candidates=300, seed=0, ga=GASettings(population=8, accuracy_generations=2, front_generations=2))
    >>> result.q.shape, sorted(result.methods)
    ((12, 6), ['ga', 'greedy', 'greedy+exchange', 'random'])
    >>> m = result.methods
    >>> bool(m["ga"]["targets_mm"] <= m["greedy+exchange"]["targets_mm"] <= m["greedy"]["targets_mm"] < m["random"]["targets_mm"])
    True
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from study.errors import ConfigError
from study.kinematics import FeasibilityChecker, sample_feasible
from study.models import ChainParameterization, Parameterization

from ._criteria import CRITERIA, NOISE_M, DesignSpace, plan_targets
from ._ga import GASettings, run_ga
from ._greedy import RANDOM_DRAWS, exchange, greedy, random_design
from ._loads import loaded_poses
from ._order import measuring_order, path_length

#: The criteria whose value is better when lower (the others: higher).
LOWER_IS_BETTER = ("targets",)

METHODS = ("ga", "greedy+exchange", "greedy", "random")
#: Exchanges from random starts added to the GA's seeds (diverse local optima to cross).
RANDOM_START_EXCHANGES = 2
RANDOM_START_SHORTLIST = 64


@dataclass(frozen=True)
class Plan:
    """A planned measurement.

    Attributes:
        q: shape (N, n_joints), rad (m for a prismatic joint): the GA's poses, in
            measuring order; one more column for a compliant model, each pose's payload
            (kg).
        criterion: what was optimised (one of :data:`CRITERIA`).
        targets_m: target name -> (3,) position in the base frame, m.
        methods: method -> {criterion values, ``sigma_mm`` {target: mm}, ``path_rad``}.
        q_by_method: method -> (N, n_joints) rad, in measuring order.
        front_value: shape (F,), the Pareto front's criterion values (prior-free), by
            increasing path; no point is dominated by another in (value, path).
        front_path_rad: shape (F,), their measuring-order path lengths, rad (the path the
            GA ranked by, :func:`study.planning.measuring_path_rad`).
        rank: parameters the candidates identify.
        candidates: how many candidates were chosen from (poses × payloads).
        timing_s: seconds per stage.
        n_joints: the robot's joints (the columns of q before a payload).
        feasibility: the feasibility tests the candidates passed, in words.
        given: the poses measured already that the plan is after (G); every method's
            figures are of the union, those G poses and its N.
        given_figures: the G poses' own criteria and ``sigma_mm`` (as a method's,
            without ``path_rad``); empty when G = 0.
    """

    q: np.ndarray
    criterion: str
    targets_m: dict
    methods: dict
    q_by_method: dict
    front_value: np.ndarray
    front_path_rad: np.ndarray
    rank: int
    candidates: int
    timing_s: dict = field(default_factory=dict)
    n_joints: int = 6
    feasibility: str = ""
    given: int = 0
    given_figures: dict = field(default_factory=dict)


#: Each criterion in words and units, for an axis or a table heading.
CRITERION_LABELS = {
    "targets": "predicted RMS position error at the targets (mm)",
    "d-optimal": "D-optimality: log det of the information (higher is better)",
    "o1": "O1: geometric mean singular value (mm per prior sigma, higher is better)",
    "o3": "O3: smallest singular value (mm per prior sigma, higher is better)",
}


def criterion_key(criterion: str) -> str:
    """The key of :meth:`DesignSpace.criteria` holding a criterion's value."""
    return {"targets": "targets_mm", "d-optimal": "d_optimal", "o1": "o1_mm", "o3": "o3_mm"}[
        criterion
    ]


def _judge(space, indices, names) -> tuple[dict, np.ndarray]:
    """Every criterion of a set, its predicted σ per target, and its poses in measuring order."""
    q = space.candidates_q[np.asarray(indices, int)]
    ordered = q[measuring_order(q, space.n_joints)]
    values = space.criteria(indices)
    values["sigma_mm"] = dict(zip(names, values["sigma_mm"], strict=True))
    values["path_rad"] = path_length(ordered, space.n_joints)
    return values, ordered


def _choose(space, n: int, seed: int, ga: GASettings, timing: dict) -> tuple[dict, object]:
    """The four methods' index sets (and the GA's result)."""
    clock = time.perf_counter()
    rng = np.random.default_rng([seed, 1])
    chosen = {"random": random_design(space, n, rng, RANDOM_DRAWS)}
    chosen["greedy"] = greedy(space, n)
    timing["greedy_s"] = time.perf_counter() - clock
    clock = time.perf_counter()
    chosen["greedy+exchange"] = exchange(space, chosen["greedy"])
    timing["exchange_s"] = time.perf_counter() - clock
    clock = time.perf_counter()
    starts = [
        exchange(
            space,
            rng.choice(space.n_candidates, n, replace=False),
            shortlist=RANDOM_START_SHORTLIST,
        )
        for _ in range(RANDOM_START_EXCHANGES)
    ]
    seeds = [chosen["greedy"], chosen["greedy+exchange"], *starts]
    result = run_ga(space, n, seeds, GASettings(**{**ga.__dict__, "seed": seed}))
    chosen["ga"] = result.best
    timing["ga_s"] = time.perf_counter() - clock
    return chosen, result


def plan(
    robot,
    n_poses: int,
    targets_m: dict | None = None,
    criterion: str = "targets",
    model="complete",
    candidates: int = 5000,
    tracker_m=None,
    seed: int = 0,
    noise_m: float = NOISE_M,
    ga: GASettings | None = None,
    payloads_kg=None,
    target_payload_kg: float = 0.0,
    given_q=None,
) -> Plan:
    """Choose n_poses feasible poses for the accuracy they buy at the targets.

    Args:
        robot: a :class:`study.kinematics.Robot` or :class:`study.kinematics.SerialRobot`.
        n_poses: N, the poses to measure.
        targets_m: name -> (3,) base-frame position, m, tool pointing down (default A, B;
            a serial arm's: :func:`study.planning.plan_targets`).
        criterion: one of :data:`CRITERIA`.
        model: ``"complete"``, ``"dh"``, or a parameterization (:func:`planning_model`).
        candidates: feasible candidates drawn to choose from.
        tracker_m: (3,) tracker, base frame, m (default the ``[workcell]``'s, else no sight tests).
        seed: feeds the candidates, the random baseline and the GA.
        noise_m: measurement noise per axis, m.
        ga: the GA's settings (default :class:`GASettings`; its seed is replaced by ``seed``).
        payloads_kg: a compliant model only (:class:`study.models.CompliantModel`): the
            masses each pose is a candidate at, kg (default 0 only); the plan's q then
            has the payload in one more column (:func:`loaded_poses`).
        target_payload_kg: a compliant model only: the mass carried at the targets, kg.
        given_q: shape (G, k), rad: poses measured already (a compliant model's with
            their payload column). The N poses are chosen for the union, and every
            figure is the union's (:class:`DesignSpace`'s ``given_q``).

    Returns:
        A :class:`Plan`.
    """
    if criterion not in CRITERIA:
        raise ConfigError(f"criterion {criterion!r}: expected one of {', '.join(CRITERIA)}")
    if not 1 <= n_poses <= candidates:
        raise ConfigError(f"poses {n_poses}: expected between 1 and the {candidates} candidates")
    targets_m, targets_q = plan_targets(robot, targets_m)
    model = planning_model(robot, model)
    timing = {}
    clock = time.perf_counter()
    checker = FeasibilityChecker(robot, tracker_m=tracker_m)
    candidates_q = sample_feasible(robot, candidates, np.random.default_rng([seed, 0]), checker)
    timing["candidates_s"] = time.perf_counter() - clock
    clock = time.perf_counter()
    candidates_q, targets_q = loaded_poses(
        model, candidates_q, targets_q, payloads_kg, target_payload_kg
    )
    space = DesignSpace(model, candidates_q, targets_q, noise_m, criterion, given_q)
    timing["design_space_s"] = time.perf_counter() - clock
    _check_rank(space, n_poses)
    chosen, result = _choose(space, n_poses, seed, ga or GASettings(), timing)
    return _assemble(space, chosen, result, targets_m, criterion, timing, checker.description)


def _check_rank(space, n_poses: int) -> None:
    """Refuse N poses that cannot see every identifiable parameter (the given ones count).

    Raises:
        ConfigError: 3 (N + G) coordinates are fewer than the identifiable parameters.
    """
    if 3 * (n_poses + space.n_given) < space.rank:
        after = f" after the {space.n_given} given" if space.n_given else ""
        raise ConfigError(
            f"poses {n_poses}: the {space.rank} identifiable parameters need at least "
            f"{-(-space.rank // 3) - space.n_given} poses{after} (3 coordinates each)"
        )


def planning_model(robot, model="complete"):
    """The model planned for: ``model`` itself, or the one its name gives for this robot.

    A robot with a six-row D-H table (``robot.dh``): :class:`study.models.Parameterization`
    of kind ``"complete"`` or ``"dh"``. Any other arm: ``"complete"`` only, its
    :class:`study.models.ChainParameterization` (a 6-D error on every joint placement;
    the design space keeps what the candidates identify).

    Raises:
        ConfigError: ``"dh"`` (or another name) for an arm without a six-row D-H table.
    """
    if not isinstance(model, str):
        return model
    if robot.dh is not None:  # a six-row D-H table: the D-H models
        return Parameterization(robot, model)
    if model != "complete":
        raise ConfigError(
            f"model {model!r}: the arm {robot.name!r} has no D-H table (a [dh] file's); "
            "expected 'complete'"
        )
    return ChainParameterization(robot)


def _assemble(space, chosen, result, targets_m, criterion, timing, feasibility) -> Plan:
    """The :class:`Plan`: each method's set judged and ordered, the front's values and paths."""
    methods, ordered = {}, {}
    for name in METHODS:
        methods[name], ordered[name] = _judge(space, chosen[name], list(targets_m))
    key = criterion_key(criterion)
    front = [_judge(space, s, list(targets_m))[0] for s in result.front]
    value = np.array([f[key] for f in front])
    path = np.array([f["path_rad"] for f in front])
    kept = non_dominated(value if criterion in LOWER_IS_BETTER else -value, path)
    return Plan(
        q=ordered["ga"],
        criterion=criterion,
        targets_m={k: tuple(map(float, v)) for k, v in targets_m.items()},
        methods=methods,
        q_by_method=ordered,
        front_value=value[kept],
        front_path_rad=path[kept],
        rank=space.rank,
        candidates=space.n_candidates,
        timing_s=timing,
        n_joints=space.n_joints,
        feasibility=feasibility,
        given=space.n_given,
        given_figures=_given_figures(space, list(targets_m)),
    )


def _given_figures(space, names) -> dict:
    """The given poses' own criteria and σ per target (empty without given poses)."""
    if not space.n_given:
        return {}
    values = space.criteria(np.zeros(0, int))
    values["sigma_mm"] = dict(zip(names, values["sigma_mm"], strict=True))
    return values


def non_dominated(cost: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Indices of the points (cost, path), both minimised, that no other point dominates.

    A point is dominated when another is no worse in both and better in one. The prior-free
    value the plan reports can order two sets the other way from the cost the GA ranked
    by (they differ by the prior, a fraction 1e-3); those points are dropped here. Equal
    points keep the first. Returned by increasing path (then cost).

    Example:
        >>> non_dominated(np.array([1.0, 2.0, 1.5, 3.0]), np.array([5.0, 3.0, 4.0, 3.5])).tolist()
        [1, 2, 0]
    """
    cost, path = np.asarray(cost, float), np.asarray(path, float)
    kept = []
    for i in np.lexsort((cost, path)):
        if not kept or cost[i] < min(cost[k] for k in kept):
            kept.append(int(i))
    return np.array(kept, int)
