"""Nonlinear least squares for the fits: Levenberg-Marquardt with robust losses, in NumPy.

It minimises the same cost as ``scipy.optimize.least_squares`` with the same ``loss`` and
``f_scale``::

    cost(x) = 0.5 · f_scale² · Σ_i ρ(r_i(x)² / f_scale²)

    ρ(z) = z                     "linear"
    ρ(z) = 2 (√(1 + z) − 1)      "soft_l1"
    ρ(z) = z if z <= 1 else 2√z − 1   "huber"

and reaches the same minimiser (``tests/test_lsq.py`` checks it against SciPy on the
calibration problems: they agree to about 1e-7 of the parameters' prior sigmas, the
tolerance both stop at). Why not SciPy's solver itself:
importing ``scipy.optimize`` takes 0.3 s, more than a whole calibration of 5 000 poses
(the fits are small and well conditioned: 19 to 42 parameters, a few steps from the GA's
basin or from zero). The calibration's other SciPy needs are not on this path either
(see :mod:`study.identifiability`).

The step: Gauss-Newton in the variables ``u = x / x_scale`` with the robust loss'
curvature weights ``ρ'(z) + 2 z ρ''(z)`` (clipped at 0), as SciPy's Triggs correction
does, damped Levenberg-Marquardt style (Nielsen's update of the damping λ from the
ratio of the actual to the predicted decrease). Each step factors the weighted Jacobian
once (the eigendecomposition of AᵀA while A is well conditioned, else the SVD of A's
triangular factor), so that a rejected step costs no new factorisation.

Example:
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 20)
    >>> y = 2.0 * np.exp(-3.0 * t)
    >>> def residual(x):
    ...     return x[0] * np.exp(-x[1] * t) - y
    >>> def jacobian(x):
    ...     e = np.exp(-x[1] * t)
    ...     return np.stack([e, -x[0] * t * e], axis=1)
    >>> result = least_squares(residual, jacobian, np.array([1.0, 1.0]))
    >>> np.round(result.x, 9).tolist(), result.status > 0
    ([2.0, 3.0], True)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

LOSSES = ("linear", "soft_l1", "huber")
#: Nielsen's damping start, relative to the largest curvature.
DAMPING_START = 1e-8
#: The normal equations are used while AᵀA's eigenvalues span less than this (cond(A) < 1e5).
GRAM_RCOND = 1e-10
MESSAGES = {
    0: "The maximum number of function evaluations is exceeded.",
    1: "`gtol` termination condition is satisfied.",
    2: "`ftol` termination condition is satisfied.",
    3: "`xtol` termination condition is satisfied.",
}


@dataclass(frozen=True)
class LeastSquaresResult:
    """The solution and how it was reached.

    Attributes:
        x: shape (n,), the solution.
        cost: the robust cost at ``x`` (the formula in the module docstring).
        fun: shape (m,), the residuals at ``x``.
        nfev: residual evaluations; njev: Jacobian evaluations.
        status: 0 (evaluations exhausted), 1 (gtol), 2 (ftol) or 3 (xtol), as SciPy's.
        message: ``MESSAGES[status]``.
        squares: Σ r² at the start and after each accepted step (the convergence plot's
            trace; the plain sum whatever the loss).
    """

    x: np.ndarray
    cost: float
    fun: np.ndarray
    nfev: int
    njev: int
    status: int
    message: str
    squares: tuple[float, ...] = ()

    @property
    def success(self) -> bool:
        """Whether a tolerance stopped it (not the evaluation limit)."""
        return self.status > 0


def _loss(name: str, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ρ(z), ρ'(z) and the curvature weight max(ρ'(z) + 2zρ''(z), 0), each shape of z."""
    if name == "linear":
        one = np.ones_like(z)
        return z, one, one
    if name == "soft_l1":
        root = np.sqrt(1.0 + z)
        return 2.0 * (root - 1.0), 1.0 / root, 1.0 / (root * root * root)
    if name == "huber":
        inside = z <= 1.0
        root = np.sqrt(np.where(inside, 1.0, z))
        rho = np.where(inside, z, 2.0 * root - 1.0)
        return rho, np.where(inside, 1.0, 1.0 / root), np.where(inside, 1.0, 0.0)
    raise ValueError(f"loss {name!r}: expected one of {', '.join(LOSSES)}")


def _curvature(weighted: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The eigenvalues (n,) and eigenvectors (rows of (n, n)) of AᵀA for A (m, n).

    From AᵀA itself where A is well conditioned (its eigenvalues then keep at least six
    digits), else from the SVD of A's triangular factor, which keeps the small ones.
    """
    n = weighted.shape[1]
    gram = weighted.T @ weighted
    values, vectors = np.linalg.eigh(gram)
    if values[0] > GRAM_RCOND * values[-1] > 0:
        return values[::-1].copy(), vectors[:, ::-1].T.copy()
    _, s, vt = np.linalg.svd(np.linalg.qr(weighted, mode="r"))  # vt: (n, n) even if m < n
    s2 = np.zeros(n)
    s2[: s.size] = s * s
    return s2, vt


Weights = tuple[np.ndarray, np.ndarray]


@dataclass
class _Iterate:
    """The solver's point and its state: x, residuals, cost, loss weights, damping."""

    x: np.ndarray
    r: np.ndarray
    cost: float
    weights: Weights
    nfev: int = 1
    damping: float = -1.0  # below 0: not yet set (the first step sets it)
    grow: float = 2.0
    squares: list[float] = field(default_factory=list)

    def accept(self, x: np.ndarray, r: np.ndarray, cost: float, weights: Weights) -> None:
        self.x, self.r, self.cost, self.weights = x, r, cost, weights
        self.squares.append(float(r @ r))


def _robust_cost(
    residual: Callable[[np.ndarray], np.ndarray], loss: str, c2: float | np.ndarray
) -> Callable[[np.ndarray], tuple[np.ndarray, float, Weights | None]]:
    """The cost function: x -> (residuals, robust cost, (ρ', curvature weights)).

    ``c2`` is f_scale², one for all residuals or one per residual (shape (m,)): the
    cost is then ½ Σ_i c2_i ρ(r_i² / c2_i). A non-finite residual gives an infinite
    cost and no weights (None).
    """

    def evaluate(x: np.ndarray) -> tuple[np.ndarray, float, Weights | None]:
        r = np.asarray(residual(x), dtype=float)
        if not np.all(np.isfinite(r)):
            return r, np.inf, None
        rho, d1, curvature = _loss(loss, r * r / c2)
        if np.ndim(c2):
            return r, 0.5 * float(np.sum(c2 * rho)), (d1, curvature)
        return r, 0.5 * float(c2) * float(np.sum(rho)), (d1, curvature)

    return evaluate


def _damped_step(
    state: _Iterate,
    evaluate: Callable[[np.ndarray], tuple[np.ndarray, float, Weights | None]],
    scale: np.ndarray,
    curvature: tuple[np.ndarray, np.ndarray, np.ndarray],
    tolerances: tuple[float, float, int],
) -> int:
    """Damp until a step is accepted (0) or a stop: 2 (ftol), 3 (xtol), 0 at max_nfev too.

    The first call sets the damping: DAMPING_START times the largest curvature.

    ``curvature`` is ``(s2, vt, projected)``: AᵀA's eigenvalues, its eigenvectors (rows)
    and the gradient in that basis; ``tolerances`` is ``(ftol, xtol, max_nfev)``.
    """
    s2, vt, projected = curvature
    ftol, xtol, max_nfev = tolerances
    if state.damping < 0:
        state.damping = DAMPING_START * max(float(s2[0]) if s2.size else 0.0, 1e-300)
    u_norm = float(np.linalg.norm(state.x / scale))
    while state.nfev < max_nfev:
        # In the eigenbasis (vt is orthogonal, n x n) the damped step is diagonal:
        # step = -vtᵀ c, and the model's decrease is Σ p·c − ½ Σ s²·c².
        coefficients = projected / (s2 + state.damping)
        step = -(vt.T @ coefficients)
        predicted = float(projected @ coefficients - 0.5 * np.sum(s2 * coefficients**2))
        step_norm = float(np.linalg.norm(coefficients))
        if step_norm <= xtol * (xtol + u_norm):
            return 3
        trial = state.x + step * scale
        r_trial, cost_trial, weights_trial = evaluate(trial)
        state.nfev += 1
        actual = state.cost - cost_trial
        if weights_trial is not None and abs(actual) <= ftol * state.cost:
            if actual >= 0:  # no change left to make: the step is kept if it is no worse
                state.accept(trial, r_trial, cost_trial, weights_trial)
            return 2
        ratio = actual / predicted if predicted > 0 else -1.0
        if weights_trial is not None and ratio > 0:
            state.accept(trial, r_trial, cost_trial, weights_trial)
            state.damping *= max(1.0 / 3.0, 1.0 - (2.0 * ratio - 1.0) ** 3)
            state.grow = 2.0
            return 0
        state.damping *= state.grow
        state.grow *= 2.0
    return 0


def least_squares(
    residual: Callable[[np.ndarray], np.ndarray],
    jacobian: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    x_scale: np.ndarray | None = None,
    loss: str = "linear",
    f_scale: float | np.ndarray = 1.0,
    ftol: float = 1e-12,
    xtol: float = 1e-12,
    gtol: float = 1e-12,
    max_nfev: int = 200,
) -> LeastSquaresResult:
    """Minimise the robust cost of ``residual`` from ``x0``.

    Args:
        residual: x (n,) -> residuals (m,), any unit.
        jacobian: x (n,) -> d residual / d x, shape (m, n).
        x0: shape (n,), the start.
        x_scale: shape (n,), the typical size of each variable (default ones); the
            steps are taken in ``x / x_scale``.
        loss: ``"linear"``, ``"soft_l1"`` or ``"huber"``.
        f_scale: the residual size where the robust loss bends, in the residuals' unit:
            one number, or shape (m,), one per residual (residuals of mixed kinds).
        ftol: stop when a step lowers the cost by less than ``ftol`` of it.
        xtol: stop when the scaled step is below ``xtol · (xtol + |x / x_scale|)``.
        gtol: stop when the largest entry of the scaled gradient is below ``gtol`` of its
            value at the start.
        max_nfev: the most residual evaluations.

    Returns:
        A :class:`LeastSquaresResult`.
    """
    x = np.array(x0, dtype=float)
    scale = np.ones_like(x) if x_scale is None else np.asarray(x_scale, dtype=float)
    c2 = float(f_scale) ** 2 if np.ndim(f_scale) == 0 else np.asarray(f_scale, float) ** 2
    evaluate = _robust_cost(residual, loss, c2)
    r, cost, weights = evaluate(x)
    if weights is None:
        raise ValueError("the residuals at the start are not finite")
    state = _Iterate(x, r, cost, weights, squares=[float(r @ r)])
    njev, first, status = 0, None, 0
    while state.nfev < max_nfev:
        d1, curvature = state.weights
        j = np.asarray(jacobian(state.x), dtype=float) * scale  # d r / d u
        njev += 1
        gradient = j.T @ (d1 * state.r)  # of the cost in u
        largest = float(np.max(np.abs(gradient), initial=0.0))
        first = largest if first is None else first
        if largest <= gtol * first:
            status = 1
            break
        s2, vt = _curvature(j * np.sqrt(curvature)[:, None])
        status = _damped_step(
            state, evaluate, scale, (s2, vt, vt @ gradient), (ftol, xtol, max_nfev)
        )
        if status:
            break
    result = (state.x, state.cost, state.r, state.nfev, njev, status, MESSAGES[status])
    return LeastSquaresResult(*result, tuple(state.squares))
