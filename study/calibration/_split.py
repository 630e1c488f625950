"""Seeded splits of measurement rows: a training/holdout split and k folds.

Example:
    >>> train, holdout = split_rows(10, 0.3, seed=0)
    >>> len(train), len(holdout), sorted(train.tolist() + holdout.tolist()) == list(range(10))
    (7, 3, True)
    >>> [len(fold) for fold in fold_indices(10, 3, seed=0)]
    [4, 3, 3]
"""

from __future__ import annotations

import numpy as np

from study.errors import IdentificationError

#: ``(training rows, held-out rows)``: two sorted int arrays of row indices.
Split = tuple[np.ndarray, np.ndarray]


def split_rows(n: int, fraction: float, seed: int) -> Split:
    """A seeded split of ``n`` rows into training and holdout indices.

    Args:
        n: the number of rows.
        fraction: the share held out, in [0, 1) (rounded to whole rows).
        seed: seeds the permutation.

    Returns:
        ``(train, holdout)``, each a sorted int array of row indices.
    """
    n_holdout = int(round(fraction * n))
    order = np.random.default_rng(seed).permutation(n)
    return np.sort(order[n_holdout:]), np.sort(order[:n_holdout])


def fold_indices(n: int, k: int, seed: int) -> list[np.ndarray]:
    """K seeded folds of ``range(n)`` (sizes differ by at most one), each sorted.

    Args:
        n: the number of rows.
        k: the number of folds, 2 <= k <= n.
        seed: seeds the assignment.

    Returns:
        k sorted int arrays that partition ``range(n)``.

    Raises:
        IdentificationError: k out of range.
    """
    if not 2 <= k <= n:
        raise IdentificationError(
            f"k-fold cross-validation: k = {k} with {n} rows; expected 2 <= k <= {n}"
        )
    order = np.random.default_rng(seed).permutation(n)
    return [np.sort(fold) for fold in np.array_split(order, k)]
