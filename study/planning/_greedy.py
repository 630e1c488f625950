"""The baselines a planner must beat: random poses, greedy selection, greedy with exchange.

``greedy`` adds, one at a time, the candidate that lowers the cost most (the information
matrix starts at the prior, so the first picks are defined). ``exchange`` is Fedorov's
exchange: swap one chosen pose for one unchosen while that lowers the cost, best swap
first. Both evaluate every candidate at once with rank-3 updates of the inverse
information (Woodbury): a pose adds A_iᵀA_i/σ², three rows.

Example:
    >>> import numpy as np
    >>> from study.kinematics import load_robot, sample_feasible
    >>> from study.models import Parameterization
    >>> from study.planning import DesignSpace, default_targets_q
    >>> robot = load_robot("ur5")
    >>> q = sample_feasible(robot, 300, np.random.default_rng(0))
    >>> space = DesignSpace(Parameterization(robot, "complete"), q, default_targets_q(robot))
    >>> chosen = greedy(space, 12)
    >>> better = exchange(space, chosen)
    >>> bool(space.cost(better) <= space.cost(chosen) < space.cost(random_design(space, 12, np.random.default_rng(0))))
    True
"""

from __future__ import annotations

import numpy as np

#: An exchange is taken only if it lowers the cost by more than this fraction.
EXCHANGE_RTOL = 1e-9
EXCHANGE_ROUNDS = 50
#: Candidates an exchange round considers: the best to add to the whole set.
SHORTLIST = 128
#: The random baseline: the draw of median cost among this many.
RANDOM_DRAWS = 21


def random_design(space, n: int, rng: np.random.Generator, draws: int = 1) -> np.ndarray:
    """N distinct candidate indices at random; of ``draws`` such sets, the one of median cost."""
    sets = np.array([rng.choice(space.n_candidates, size=n, replace=False) for _ in range(draws)])
    return sets[np.argsort(space.cost(sets))[len(sets) // 2]]


def costs_if_added(space, information: np.ndarray, pool: np.ndarray) -> np.ndarray:
    """The cost after adding each candidate of ``pool`` (K,) to a set of information (r, r)."""
    if space.criterion == "o3":
        return space.cost_of_information(information + space.information[pool])
    inverse = np.linalg.inv(information)
    a = space.a[pool] / space.noise_m  # (K, 3, r)
    rows = a.reshape(-1, space.rank)  # one GEMM for all K, not K small ones
    w = (rows @ inverse).reshape(a.shape)
    k = np.eye(3) + np.einsum("kir,kjr->kij", w, a)  # (K, 3, 3): I + a M⁻¹ aᵀ
    if space.criterion == "targets":
        b = space.b.reshape(-1, space.rank)  # (3T, r)
        g = b @ inverse  # (3T, r)
        p = (rows @ g.T).reshape(len(pool), 3, -1)  # (K, 3, 3T): a M⁻¹ Bᵀ
        reduction = np.einsum("kit,kit->k", p, np.linalg.solve(k, p))
        return (float(np.einsum("ti,ti->", g, b)) - reduction) / len(space.b)
    _, logdet = np.linalg.slogdet(information)
    return -(logdet + np.linalg.slogdet(k)[1])


def greedy(space, n: int, start: np.ndarray | None = None) -> np.ndarray:
    """Indices (n,) chosen one by one, each the best addition to those before (in that order)."""
    chosen = [] if start is None else [int(i) for i in start]
    information = space.information_of(np.array(chosen, int))
    free = np.ones(space.n_candidates, bool)
    free[chosen] = False
    while len(chosen) < n:
        pool = np.flatnonzero(free)
        pick = int(pool[np.argmin(costs_if_added(space, information, pool))])
        chosen.append(pick)
        free[pick] = False
        information = information + space.information[pick]
    return np.array(chosen, int)


def exchange(
    space, indices: np.ndarray, rounds: int = EXCHANGE_ROUNDS, shortlist: int = SHORTLIST
) -> np.ndarray:
    """Fedorov exchange from ``indices`` (N,), in Cook and Nachtsheim's modified form.

    Each round ranks the unchosen candidates by what adding them to the whole set would
    give and keeps the best ``shortlist``; then each chosen pose in turn is swapped for the
    shortlisted candidate that lowers the cost most, if any does. Rounds repeat until one
    makes no swap (or ``rounds`` ran). ``shortlist >= n_candidates`` is the full exchange.

    Returns:
        Indices (N,): no single swap with a shortlisted candidate lowers the cost.
    """
    chosen = np.array(indices, int)
    information = space.information_of(chosen)
    cost = float(space.cost_of_information(information))
    for _ in range(rounds):
        free = np.ones(space.n_candidates, bool)
        free[chosen] = False
        pool = np.flatnonzero(free)
        if shortlist < len(pool):
            ranked = np.argsort(costs_if_added(space, information, pool), kind="stable")
            pool = np.sort(pool[ranked[:shortlist]])
        swapped = False
        for slot in range(len(chosen)):
            without = information - space.information[chosen[slot]]
            costs = costs_if_added(space, without, pool)
            k = int(np.argmin(costs))
            if costs[k] < cost - EXCHANGE_RTOL * abs(cost):
                cost, incoming = float(costs[k]), int(pool[k])
                pool[k] = chosen[slot]
                chosen[slot] = incoming
                information = without + space.information[incoming]
                swapped = True
        if not swapped:
            break
    return chosen
