"""A drift with temperature or with time: :class:`DriftModel`.

Each row carries one more number, the drift variable v (a file's ``temperature_c``, °C,
or ``time_s``, s), and d = v − v_ref, v_ref the training rows' mean (stored). The wrapped
model (any :class:`~study.models.KinematicModel`) is the arm at v_ref; the measured point
at v is

- ``temperature_c``: thermal expansion, every length of the arm (links and tool point)
  scaled by 1 + α·d about the base origin t (the base in the device's frame):
  P = t + (1 + α·d)·(P₀ − t), one parameter ``drift_expansion_per_k`` (α, 1/K);
- ``time_s``: the point moves at a constant velocity in the device's frame,
  P = P₀ + d·w, three parameters ``drift_{x,y,z}_m_per_s`` (w, m/s).

P₀ is the wrapped model's point. ∂P/∂α = d·(P₀ − t) and ∂P/∂w = d·I (analytic); the
wrapped model's columns are (1 + α·d)·∂P₀/∂x − α·d·∂t/∂x (∂t/∂x by central differences
of the base pose, a second-order term). What a fitted α means (the arm's, the tracker's
and the air's expansions are confounded): docs/method.md, "A drift with temperature or
time".

The poses this model takes are its wrapped model's (a payload column kept) with the
drift variable appended as the last column (:meth:`DriftModel.with_column`).

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> from study.models import Parameterization
    >>> model = DriftModel(Parameterization(load_robot("ur5"), "dh"), "temperature_c", 21.0)
    >>> model.names[-1], model.units[-1]
    ('drift_expansion_per_k', '1/K')
    >>> q = np.zeros((1, 6))
    >>> base = model.base.positions(q, np.zeros(model.base.n))
    >>> warm = model.positions(model.with_column(q, [31.0]), np.r_[np.zeros(model.base.n), 1e-5])
    >>> bool(np.allclose(warm, base * (1 + 1e-4)))
    True
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from study.errors import MeasurementError

from ._protocol import AtPoses, KinematicModel
from ._wrapper import Extension

#: The drift variables: the measurements' column -> (parameter names, unit, prior σ).
#: α's prior: 5e-5 /K (steel 1.2e-5, aluminium 2.3e-5); w's: 1e-7 m/s (0.36 mm/h).
DRIFT_VARIABLES: dict[str, tuple[tuple[str, ...], str, float]] = {
    "temperature_c": (("drift_expansion_per_k",), "1/K", 5e-5),
    "time_s": (("drift_x_m_per_s", "drift_y_m_per_s", "drift_z_m_per_s"), "m/s", 1e-7),
}
#: ``calibrate --drift`` word -> the measurements' column.
DRIFT_OPTIONS = {"temperature": "temperature_c", "time": "time_s"}
#: Step of the central differences of the base origin, in each parameter's unit.
FRAME_STEP = 1e-7


def drift_column(measurements: Any, variable: str) -> np.ndarray:
    """The measurements' ``temperature_c`` or ``time_s`` (N,).

    Raises:
        MeasurementError: the file has no such column (naming the file).
    """
    values = measurements.temperature_c if variable == "temperature_c" else measurements.time_s
    if values is None:
        option = next(k for k, v in DRIFT_OPTIONS.items() if v == variable)
        raise MeasurementError(
            f"{measurements.source}: the model drifts with {variable} (--drift {option}) but "
            f"the file has no {variable} column; expected a {variable} column (or a mapping's "
            f"{variable} key), or predict/compensate's --{variable.replace('_', '-')} VALUE"
        )
    return np.asarray(values, float)


class DriftModel(Extension):
    """A model whose point drifts with temperature or time: see the module docstring.

    Args:
        base: the wrapped model.
        variable: ``"temperature_c"`` or ``"time_s"`` (:data:`DRIFT_VARIABLES`).
        reference: v_ref, the training rows' mean of the variable (°C or s).
    """

    def __init__(self, base: KinematicModel, variable: str, reference: float):
        self.base = base
        self.variable = variable
        self.reference = float(reference)
        names, unit, self.prior = DRIFT_VARIABLES[variable]
        self.n_base = base.n
        self.names = tuple(base.names) + names
        self.units = tuple(base.units) + (unit,) * len(names)
        self.is_angle = np.r_[np.asarray(base.is_angle), np.zeros(len(names), bool)]
        self.n = self.n_base + len(names)

    @classmethod
    def on_rows(cls, base: KinematicModel, variable: str, measurements: Any) -> DriftModel:
        """The drift of ``base`` with v_ref the mean of these (training) rows' column."""
        return cls(base, variable, float(np.mean(drift_column(measurements, variable))))

    @staticmethod
    def with_column(poses: np.ndarray, values: Any) -> np.ndarray:
        """The wrapped model's poses (N, m) with the drift variable (N,) appended."""
        poses = np.atleast_2d(np.asarray(poses, float))
        return np.column_stack([poses, np.broadcast_to(np.asarray(values, float), len(poses))])

    def reference_poses(self, poses: np.ndarray) -> np.ndarray:
        """``poses`` with the variable alternating at v_ref ± 1 (°C or s): a varying drift."""
        signs = np.where(np.arange(len(poses)) % 2 == 0, 1.0, -1.0)
        return self.with_column(poses, self.reference + signs)

    def _split(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The wrapped model's poses and d = v − v_ref (N,)."""
        q = np.atleast_2d(np.asarray(q, float))
        return q[:, :-1], q[:, -1] - self.reference

    def _origin(self, xb: np.ndarray) -> np.ndarray:
        """T (3,), the base origin in the device's frame."""
        return self.base.measurement_frame_pose(xb)[:3, 3]

    def positions(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, k): the wrapped model's points moved by the drift (orientations kept)."""
        poses, d = self._split(q)
        x = np.asarray(x, float)
        xb, drift = x[: self.n_base], x[self.n_base :]
        out = np.array(self.base.positions(poses, xb), float)
        if self.variable == "temperature_c":
            out[:, :3] += drift[0] * d[:, None] * (out[:, :3] - self._origin(xb))
        else:
            out[:, :3] += d[:, None] * drift
        return out

    def _origin_jacobian(self, xb: np.ndarray) -> np.ndarray:
        """∂t/∂x (3, n_base) by central differences."""
        out = np.zeros((3, self.n_base))
        for i in range(self.n_base):
            step = np.zeros(self.n_base)
            step[i] = FRAME_STEP
            out[:, i] = (self._origin(xb + step) - self._origin(xb - step)) / (2 * FRAME_STEP)
        return out

    def jacobians(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, k, n): the wrapped model's columns, scaled, then the drift's."""
        poses, d = self._split(q)
        x = np.asarray(x, float)
        xb, drift = x[: self.n_base], x[self.n_base :]
        base = np.array(self.base.jacobians(poses, xb), float)
        extra = np.zeros(base.shape[:2] + (self.n - self.n_base,))
        if self.variable == "temperature_c":
            scale = drift[0] * d
            base[:, :3] *= (1 + scale)[:, None, None]
            base[:, :3] -= scale[:, None, None] * self._origin_jacobian(xb)[None]
            points = self.base.positions(poses, xb)[:, :3]
            extra[:, :3, 0] = d[:, None] * (points - self._origin(xb))
        else:
            extra[:, :3, :] = d[:, None, None] * np.eye(3)[None]
        return np.concatenate([base, extra], axis=2)

    def at(self, q: np.ndarray) -> AtPoses:
        """This model at fixed poses q (the drift variable in the last column)."""
        q = np.atleast_2d(np.asarray(q, float))
        return AtPoses(lambda x: self.positions(q, x), lambda x: self.jacobians(q, x))

    def batch(self, q: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        """Parameter sets (P, n) to positions (P, N, 3), for the GA (t at x = 0)."""
        poses, d = self._split(q)
        positions_of = self.base.batch(poses)
        origin = self._origin(np.zeros(self.n_base))
        temperature = self.variable == "temperature_c"

        def evaluate(x: np.ndarray) -> np.ndarray:
            x = np.atleast_2d(np.asarray(x, float))
            out = np.array(positions_of(x[:, : self.n_base]), float)
            drift = x[:, self.n_base :]
            if temperature:
                out[..., :3] += (drift[:, :1, None] * d[None, :, None]) * (out[..., :3] - origin)
            else:
                out[..., :3] += d[None, :, None] * drift[:, None, :]
            return out

        return evaluate

    def prior_sigma(self, length_m: float, angle_rad: float) -> np.ndarray:
        """Shape (n,): the wrapped model's prior sigmas, then the drift's."""
        return np.r_[
            self.base.prior_sigma(length_m, angle_rad), np.full(self.n - self.n_base, self.prior)
        ]

    def own_prior_sigma(self) -> np.ndarray:
        """The drift's MAP prior σ: its own prior."""
        return np.full(self.n - self.n_base, self.prior)

    def target_at(self, x: np.ndarray, point_in_base: np.ndarray, value: float) -> np.ndarray:
        """The point (3,) the wrapped model must reach: at v = ``value`` it drifts onto ``point_in_base``.

        Both in the base frame, m.
        """
        d = float(value) - self.reference
        drift = np.asarray(x, float)[self.n_base :]
        if self.variable == "temperature_c":  # lengths scale about the base origin
            return np.asarray(point_in_base, float) / (1 + drift[0] * d)
        rotation = self.measurement_frame_pose(x)[:3, :3]
        return np.asarray(point_in_base, float) - rotation.T @ (d * drift)

    def describe(self) -> dict[str, Any]:
        """The wrapped model's description, with the drift's variable and reference."""
        out = dict(self.base.describe())
        out.update(
            n_parameters=self.n, drift={"variable": self.variable, "reference": self.reference}
        )
        return out
