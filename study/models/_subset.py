"""A calibration model that fits only some parameters of another, holding the rest at zero.

:class:`SubsetParameterization` offers the same interface as the model it restricts, so a
fit takes it as it is: the ``frame+tool`` and ``theta+frame+tool`` candidates of
cross-validation are subsets of the ``dh`` model with an unknown frame and tool.

Example:
    >>> from study import load_robot
    >>> from study.models import Parameterization
    >>> base = Parameterization(load_robot("ur5"), "dh", measurement_frame="unknown", tool_point="unknown")
    >>> frame_and_tool_only(base).n
    9
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from study.errors import IdentificationError
from study.kinematics import DHOffsets

from ._parameterization import Batch, registration_names
from ._protocol import AtPoses, KinematicModel
from ._wrapper import Wrapper


class SubsetParameterization(Wrapper):
    """A :class:`~study.models.Parameterization` with only some parameters free.

    Implements :class:`study.models.KinematicModel`. The others are held at zero (their
    nominal value). Every method takes and returns the
    reduced vector x (shape (n,)), in the order of ``names``.

    Args:
        base: the full parameterization.
        free: the names (or indices) of the parameters to fit.
        label: a short name for reports (default ``"subset"``).

    Example:
        >>> from study import load_robot
        >>> from study.models import Parameterization
        >>> full = Parameterization(load_robot("ur5"), "dh", None, "unknown", "unknown")
        >>> model = frame_and_tool_only(full)
        >>> model.n, full.n, model.names[:2]
        (9, 33, ('tool_x_m', 'tool_y_m'))
    """

    def __init__(self, base: KinematicModel, free: Sequence[str | int], label: str = "subset"):
        names = list(base.names)
        index = []
        for item in free:
            if isinstance(item, str):
                if item not in names:
                    raise IdentificationError(
                        f"parameter {item!r} is not in the {base.kind} model; names are {', '.join(names)}"
                    )
                index.append(names.index(item))
            else:
                index.append(int(item))
        if len(set(index)) != len(index) or not all(0 <= i < base.n for i in index):
            raise IdentificationError(
                f"free parameters {list(free)!r}: expected distinct parameters of the {base.kind} model"
            )
        self.base = base
        self.label = label
        self.index = np.array(sorted(index), dtype=int)
        self.names = tuple(base.names[i] for i in self.index)
        self.units = tuple(base.units[i] for i in self.index)
        self.is_angle = np.asarray(base.is_angle)[self.index]
        self.n = len(self.index)

    def full(self, x: np.ndarray) -> np.ndarray:
        """Shape (base.n,) (or (P, base.n) for x (P, n)): x in the base model's vector, zeros elsewhere."""
        x = np.asarray(x, float)
        out = np.zeros(x.shape[:-1] + (self.base.n,))
        out[..., self.index] = x
        return out

    def positions(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 3): the measured points predicted for q (N, 6) and x (n,), m."""
        return self.base.positions(q, self.full(x))

    def jacobians(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 3, n): ∂P/∂x."""
        return self.base.jacobians(q, self.full(x))[:, :, self.index]

    def at(self, q: np.ndarray) -> AtPoses:
        """This model at fixed poses: ``positions(x)`` (N, 3), ``jacobians(x)`` (N, 3, n)."""
        base = self.base.at(q)
        return AtPoses(
            lambda x: base.positions(self.full(x)),
            lambda x: base.jacobians(self.full(x))[:, :, self.index],
        )

    def batch(self, q: np.ndarray) -> Batch:
        """A function mapping parameter sets (P, n) to positions (P, N, 3), for the GA."""
        positions_of = self.base.batch(q)
        return lambda x: positions_of(self.full(np.atleast_2d(x)))

    def prior_sigma(self, length_m: float, angle_rad: float) -> np.ndarray:
        """Shape (n,): the base model's prior sigmas of the free parameters."""
        return self.base.prior_sigma(length_m, angle_rad)[self.index]

    def links(self, x: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """The six link transforms (4, 4) and the tool in D-H frame 6 (4, 4), for x."""
        return self.base.links(self.full(x))

    def pinocchio_model(self, x: np.ndarray) -> pin.Model:
        """A Pinocchio model of the robot with parameters x."""
        return self.base.pinocchio_model(self.full(x))

    def measurement_frame_pose(self, x: np.ndarray) -> np.ndarray:
        """(4, 4): the robot's base frame in the measuring device's frame, for x."""
        return self.base.measurement_frame_pose(self.full(x))

    def offsets(self, x: np.ndarray) -> DHOffsets | None:
        """The D-H offsets in x (``dh`` model), else None."""
        return self.base.offsets(self.full(x))

    def describe(self) -> dict[str, Any]:
        """The base model's description, with the free parameters and the label."""
        out = dict(self.base.describe())
        out.update(
            n_parameters=self.n,
            subset=self.label,
            free_parameters=list(self.names),
            base_n_parameters=self.base.n,
        )
        return out


def frame_and_tool_only(base: KinematicModel) -> SubsetParameterization:
    """Only the measurement frame (if unknown) and the measured point (if unknown) free."""
    free = registration_names(base.names)
    if not free:
        raise IdentificationError(
            "frame+tool: the model has neither an unknown measurement frame nor an unknown tool point"
        )
    return SubsetParameterization(base, free, "frame+tool")
