"""Per-row weights from the stated standard deviations of the measured points.

A tracker states σ_i per coordinate (about 0.01 mm), far below what a real arm's fit
leaves (0.1 to 0.5 mm: the model's own error, the arm's repeatability). Weighting by
1/σ_i² alone would then trust some rows hundreds of times more than others for a
difference the residuals do not show. The variance of a row's residual is taken as the
sum of two components, the stated one and the model's:

    v_ia = σ_ia² + τ²,    τ² = max(s² − mean(σ²), 0),

``s`` the per-axis noise of the unweighted fit (dof-corrected) and the mean over the
fitted rows and axes. Each residual coordinate is multiplied by
``w_ia = √(median(v) / v_ia)``: one where the rows' variances are equal (the fit then is
the unweighted one, bit for bit), about one where τ dominates, 1/σ where the stated σ
do. The weighted residuals have the unit of a typical row (median variance), so the
fit's noise figure stays in m and the parameters' covariance, σ_w² (J_wᵀ J_w)⁻¹, holds
for any normalisation.

The weights enter at one place: the fit's poses carry them as three extra columns, and
:class:`RowWeighted` multiplies the model's first three target columns (and their
Jacobians) by them, so every stage that subsets rows (the GA's poses, the robust fit's
inliers, the covariance) takes each row's weight with it.

Example:
    >>> import numpy as np
    >>> std = np.array([[1e-5, 1e-5, 1e-5], [4e-5, 4e-5, 4e-5]])
    >>> row_weights(std, 0.0)[:, 0].round(6).tolist()
    [2.915476, 0.728869]
    >>> row_weights(np.full((3, 3), 2e-5), 1e-8)[0].tolist()
    [1.0, 1.0, 1.0]
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from study.models import AtPoses, FitModel

#: Weight columns appended to the fit's poses, one per position axis.
WEIGHT_COLUMNS = 3


def model_error_variance(noise_m: float, std_m: np.ndarray) -> float:
    """τ², m²: what the unweighted fit's noise leaves beyond the stated variances (>= 0)."""
    if not np.isfinite(noise_m):
        return 0.0
    return max(float(noise_m) ** 2 - float(np.mean(np.square(std_m))), 0.0)


def row_weights(std_m: np.ndarray, tau2_m2: float) -> np.ndarray:
    """Shape (N, 3): w = √(median(v) / v), v = σ² + τ² per row and axis."""
    variance = np.square(std_m) + tau2_m2
    return np.sqrt(np.median(variance) / variance)


class RowWeighted:
    """A model whose poses carry row weights: (N, k + 3), the model's poses then w (N, 3).

    Its outputs are the wrapped model's with the first three columns (the point) times
    w; the targets it is fitted to must be weighted the same (:func:`weighted_targets`).
    """

    def __init__(self, model: FitModel):
        self.base = model

    @property
    def names(self) -> tuple[str, ...]:
        """The parameter names."""
        return self.base.names

    @property
    def n(self) -> int:
        """The number of parameters."""
        return self.base.n

    @staticmethod
    def _split(q: np.ndarray, columns: int) -> tuple[np.ndarray, np.ndarray]:
        weights = np.ones((q.shape[0], columns))
        weights[:, :WEIGHT_COLUMNS] = q[:, -WEIGHT_COLUMNS:]
        return q[:, :-WEIGHT_COLUMNS], weights

    def positions(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, c): the weighted outputs."""
        values = self.base.positions(q[:, :-WEIGHT_COLUMNS], x)
        return values * self._split(q, values.shape[1])[1]

    def jacobians(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, c, n)."""
        values = self.base.jacobians(q[:, :-WEIGHT_COLUMNS], x)
        return values * self._split(q, values.shape[1])[1][:, :, None]

    def batch(self, q: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        """Parameter sets (P, n) -> weighted outputs (P, N, c), for the GA."""
        poses, weights = q[:, :-WEIGHT_COLUMNS], q[:, -WEIGHT_COLUMNS:]
        of = self.base.batch(poses)

        def weighted(x: np.ndarray) -> np.ndarray:
            values = of(x)
            full = np.ones(values.shape[1:])
            full[:, :WEIGHT_COLUMNS] = weights
            return values * full[None]

        return weighted

    def at(self, q: np.ndarray) -> AtPoses:
        """This model at fixed poses: ``positions(x)`` (N, c), ``jacobians(x)`` (N, c, n)."""
        base = self.base.at(q[:, :-WEIGHT_COLUMNS])
        w = q[:, -WEIGHT_COLUMNS:]

        def full(columns: int) -> np.ndarray:
            out = np.ones((q.shape[0], columns))
            out[:, :WEIGHT_COLUMNS] = w
            return out

        def positions(x: np.ndarray) -> np.ndarray:
            values = base.positions(x)
            return values * full(values.shape[1])

        def jacobians(x: np.ndarray) -> np.ndarray:
            values = base.jacobians(x)
            return values * full(values.shape[1])[:, :, None]

        return AtPoses(positions, jacobians)


def weighted_targets(targets: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Shape (N, c): the targets with the first three columns times the weights (N, 3)."""
    out = np.array(targets, dtype=float)
    out[:, :WEIGHT_COLUMNS] *= weights
    return out
