"""What a set of measurements can see: rank, singular values, unseen combinations.

The identification Jacobian (rows: measured coordinates, columns: parameters) is
scaled column by column to unit norm, so that metres and radians compare. Its rank
says how many parameters the data identify; QR with column pivoting picks which
ones to fit; the null space says which combinations the data cannot see.

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> from study.models import SymbolicModel
    >>> from study.kinematics import parameter_names
    >>> robot = load_robot("ur5")
    >>> q = robot.sample_configurations(50, np.random.default_rng(0))
    >>> jacobian = SymbolicModel.for_robot(robot).jacobians(q, np.zeros(24)).reshape(-1, 24)
    >>> report = analyse(jacobian, parameter_names())
    >>> report.rank, report.n_parameters
    (19, 24)
    >>> "d_theta_rad[5]" in report.unidentifiable
    True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from study.errors import IdentificationError
from study.models import DriftModel, FitModel, KinematicModel

RANK_RTOL = 1e-9
COEFFICIENT_TOL = 1e-6
#: Column norms this close (relative) count as equal in the pivot order.
TIE_RTOL = 1e-9
#: The rank a pose set must reach is that of this many random poses.
REFERENCE_POSES = 100


@dataclass(frozen=True)
class IdentifiabilityReport:
    """The identifiability of a parameter set from one stacked Jacobian.

    Attributes:
        names: parameter names, shape (n,).
        rank: the numerical rank of the column-scaled Jacobian.
        singular_values: shape (n,), of the column-scaled Jacobian, descending.
        condition_number: σ_max / σ_rank (of what is fitted).
        identifiable: indices of the parameters fitted (QR pivots), ascending.
        unidentifiable: names of the parameters held at their prior value.
        null_combinations: the combinations the data cannot see, each a dict
            name -> coefficient (unscaled units), normalised so the largest magnitude is 1
            and the first coefficient is positive.
    """

    names: tuple[str, ...]
    rank: int
    singular_values: np.ndarray
    condition_number: float
    identifiable: np.ndarray
    unidentifiable: tuple[str, ...]
    null_combinations: tuple[dict, ...] = field(default_factory=tuple)

    @property
    def n_parameters(self) -> int:
        """The number of parameters, n."""
        return len(self.names)

    def describe_null(self) -> list[str]:
        """Each unseen combination as text, e.g. ``'d_d_m[1] - d_d_m[2]'``."""
        lines = []
        for combo in self.null_combinations:
            terms = []
            for name, coef in combo.items():
                sign = "-" if coef < 0 else "+"
                magnitude = "" if abs(abs(coef) - 1) < 1e-6 else f"{abs(coef):.4g}·"
                terms.append(f"{sign} {magnitude}{name}")
            text = " ".join(terms)
            lines.append(text[2:] if text.startswith("+ ") else text)
        return lines

    def summary(self) -> dict:
        """A JSON-ready dict."""
        return {
            "rank": self.rank,
            "n_parameters": self.n_parameters,
            "condition_number": float(self.condition_number),
            "singular_values": [float(s) for s in self.singular_values],
            "identifiable": [self.names[i] for i in self.identifiable],
            "unidentifiable": list(self.unidentifiable),
            "unseen_combinations": self.describe_null(),
        }


def _null_basis_rref(null: np.ndarray) -> np.ndarray:
    """Rows spanning the same space as the rows of ``null`` (k, n), in reduced echelon form."""
    basis = null.copy()
    k, n = basis.shape
    row = 0
    for col in np.argsort(-np.max(np.abs(basis), axis=0), kind="stable"):
        if row == k:
            break
        pivot = row + int(np.argmax(np.abs(basis[row:, col])))
        if abs(basis[pivot, col]) < 1e-8:
            continue
        basis[[row, pivot]] = basis[[pivot, row]]
        basis[row] /= basis[row, col]
        for other in range(k):
            if other != row:
                basis[other] -= basis[other, col] * basis[row]
        row += 1
    return basis[:row]


def _triangular(matrix: np.ndarray) -> np.ndarray:
    """R of the QR factorisation of ``matrix`` (M, n): shape (min(M, n), n)."""
    return cast(np.ndarray, np.linalg.qr(matrix, mode="r"))


def pivot_order(matrix: np.ndarray) -> np.ndarray:
    """The column order of QR with column pivoting (Businger-Golub), as LAPACK's ``geqp3``.

    At each step the column with the largest norm orthogonal to the columns already
    taken comes next; of columns within ``TIE_RTOL`` of that norm, the first. (Ties are
    common here: unit-scaled columns start equal, and the columns of an unseen
    combination stay equal. LAPACK breaks them by rounding; this rule is reproducible and
    says which member of a combination is fitted: the one listed first.) The matrix
    (M, n) is first reduced to its triangular factor R (n, n), which has the same column
    geometry, so the greedy selection runs on n rows, not M.
    ``tests/test_identifiability.py`` checks the order against
    ``scipy.linalg.qr(..., pivoting=True)``, not imported here: it costs 0.2 s.

    Args:
        matrix: shape (M, n).

    Returns:
        Shape (n,): column indices, the chosen order.
    """
    work = _triangular(np.asarray(matrix, dtype=float))
    rows, n = work.shape
    order = np.arange(n)
    for k in range(min(rows, n)):
        norms = np.linalg.norm(work[k:, k:], axis=0)
        remaining = order[k:]
        ties = norms >= (1.0 - TIE_RTOL) * np.max(norms)
        pick = k + int(np.flatnonzero(ties)[np.argmin(remaining[ties])])
        if pick != k:
            work[:, [k, pick]] = work[:, [pick, k]]
            order[[k, pick]] = order[[pick, k]]
        column = work[k:, k].copy()
        alpha = np.linalg.norm(column)
        if alpha == 0.0:
            break
        column[0] += np.copysign(alpha, column[0])
        column /= np.linalg.norm(column)
        work[k:, k:] -= 2.0 * np.outer(column, column @ work[k:, k:])
    return order


def analyse(
    jacobian: np.ndarray, names: list[str] | tuple[str, ...], rtol: float = RANK_RTOL
) -> IdentifiabilityReport:
    """Analyse a stacked identification Jacobian.

    Args:
        jacobian: shape (M, n): d(measured coordinates)/d(parameters), SI units.
        names: n parameter names.
        rtol: singular values below ``rtol · σ_max`` count as zero.

    Returns:
        An :class:`IdentifiabilityReport`.
    """
    jacobian = np.asarray(jacobian, dtype=float)
    n = jacobian.shape[1]
    norms = np.linalg.norm(jacobian, axis=0)
    live = norms > rtol * max(float(np.max(norms)), 1e-300)
    scale = np.where(live, norms, 1.0)
    scaled = np.where(live, jacobian / scale, 0.0)
    # The triangular factor (n, n) has the Jacobian's singular values and right singular
    # vectors: the SVD runs on it, not on the (M, n) Jacobian (M can be 30 000).
    triangular = _triangular(scaled)
    _, singular, vt = np.linalg.svd(triangular)
    singular = np.concatenate([singular, np.zeros(n - singular.size)])
    s_max = singular[0] if singular.size else 0.0
    rank = int(np.sum(singular > rtol * s_max)) if s_max > 0 else 0
    identifiable = np.sort(pivot_order(triangular)[:rank])
    fixed = tuple(names[i] for i in range(n) if i not in set(identifiable.tolist()))
    null = vt[rank:] / scale  # back to unscaled units
    combos = []
    for row in _null_basis_rref(null) if len(null) else []:
        row = row / np.max(np.abs(row))
        row = -row if row[np.flatnonzero(np.abs(row) > COEFFICIENT_TOL)[0]] < 0 else row
        combos.append(
            {
                names[i]: float(np.round(row[i], 6))
                for i in np.flatnonzero(np.abs(row) > COEFFICIENT_TOL)
            }
        )
    condition = float(singular[0] / singular[rank - 1]) if rank else float("inf")
    return IdentifiabilityReport(
        tuple(names), rank, singular, condition, identifiable, fixed, tuple(combos)
    )


def stacked_jacobian(model: FitModel, q: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The identification Jacobian of a parameterization, its poses' rows stacked.

    Args:
        model: a parameterization (``jacobians(q, x)`` of shape (N, c, n), ``n``).
        q: shape (N, 6), joint angles in rad.
        x: shape (n,), the parameters where it is taken (SI units).

    Returns:
        Shape (N·c, n): d(measured coordinates)/d(parameters).
    """
    return model.jacobians(q, x).reshape(-1, model.n)


def check_identifiable(
    model: KinematicModel, q: np.ndarray, where: str, jacobian: np.ndarray | None = None
) -> IdentifiabilityReport:
    """Analyse the poses; refuse too few rows or a rank below what random poses give.

    Args:
        model: the parameterization to fit (with its ``robot``, ``names`` and ``n``).
        q: shape (N, 6), the training poses' joint angles in rad.
        where: what the poses are, for the error message (e.g. the file).
        jacobian: the stacked Jacobian of ``q`` at zero, if the caller has it already.

    Returns:
        The :class:`IdentifiabilityReport` of ``q`` at zero.

    Raises:
        IdentificationError: fewer rows than the reference rank needs, or a lower rank
            than :data:`REFERENCE_POSES` random poses give.
    """
    reference_q = model.robot.sample_configurations(REFERENCE_POSES, np.random.default_rng(0))
    if isinstance(model, DriftModel):  # the random poses at a varying drift variable
        reference_q = model.reference_poses(reference_q)
    reference = analyse(stacked_jacobian(model, reference_q, np.zeros(model.n)), model.names)
    needed = math.ceil(reference.rank / 3)
    if len(q) < needed:
        raise IdentificationError(
            f"{where}: {len(q)} training rows; the {reference.rank} identifiable parameters need at least {needed} rows"
        )
    if jacobian is None:
        jacobian = stacked_jacobian(model, q, np.zeros(model.n))
    report = analyse(jacobian, model.names)
    if report.rank < reference.rank:
        unseen = [name for name in report.unidentifiable if name not in reference.unidentifiable]
        raise IdentificationError(
            f"{where}: the poses leave the identification rank-deficient (rank {report.rank} of "
            f"{reference.rank}); they cannot see {', '.join(unseen)}: measure more varied configurations"
        )
    return report


def effective_sigma(jacobian: np.ndarray, index: np.ndarray, prior: np.ndarray) -> np.ndarray:
    """The prior sigma of each fitted parameter once the unfitted ones are folded into it.

    Holding a parameter at zero moves what the data see onto the fitted ones: the fitted
    values that reproduce a robot are x_I + A·x_F, with A = −J_I⁺·J_F. Their prior
    covariance is Σ_I + A·Σ_F·Aᵀ. The GA searches, and least squares scales, in these
    sigmas (e.g. on a UR5 ``d_a_m[5]`` takes up 0.0823 m × ``d_theta_rad[4]``, which is
    held at zero; the other way round θ5 would have to take up several times its prior).

    Args:
        jacobian: shape (M, n), the stacked identification Jacobian.
        index: the fitted parameters.
        prior: shape (n,), the prior sigmas.

    Returns:
        Shape (n,): the prior with the fitted entries replaced.
    """
    fixed = np.setdiff1d(np.arange(jacobian.shape[1]), index)
    out = prior.copy()
    if fixed.size:
        a = -np.linalg.lstsq(jacobian[:, index], jacobian[:, fixed], rcond=None)[0]
        out[index] = np.sqrt(prior[index] ** 2 + (a**2) @ prior[fixed] ** 2)
    return out
