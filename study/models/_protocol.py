"""What every calibration model offers a fit: the :class:`KinematicModel` protocol.

Every member of the one family (:class:`~study.models.BaseParameterization`: the D-H
table's :class:`~study.models.Parameterization`, the chain's
:class:`~study.models.ChainParameterization` and
:class:`~study.models.ChainDHParameterization`) and every wrapper
(:class:`~study.models.SubsetParameterization`, :class:`~study.models.WithOrientation`, …)
implement it explicitly (no attribute forwarding), and a test checks each against the
list of members here.

Example:
    >>> from study import load_robot
    >>> from study.models import Parameterization
    >>> isinstance(Parameterization(load_robot("ur5"), "dh"), KinematicModel)
    True
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from study.kinematics import DHOffsets, Robot


@dataclass(frozen=True)
class AtPoses:
    """A model at fixed poses: ``positions(x)`` (N, k) and ``jacobians(x)`` (N, k, n).

    Made by ``model.at(q)`` (:meth:`Parameterization.at` and the wrappers' ``at``).
    """

    positions: Callable[[np.ndarray], np.ndarray]
    jacobians: Callable[[np.ndarray], np.ndarray]


#: The members of :class:`KinematicModel`, attributes first, for explicit checks.
MEMBERS = (
    "robot",
    "kind",
    "measurement_frame",
    "tool_point",
    "base_in_measurement",
    "tool_in_flange",
    "names",
    "units",
    "is_angle",
    "n",
    "positions",
    "jacobians",
    "at",
    "batch",
    "prior_sigma",
    "links",
    "pinocchio_model",
    "measurement_frame_pose",
    "offsets",
    "describe",
)


@runtime_checkable
class FitModel(Protocol):
    """What least squares and the GA evaluate: parameters x (n,) and outputs at poses q.

    Every :class:`KinematicModel` is one; so are what a fit makes of one for its targets:
    :class:`~study.models.WithOrientation` (positions and weighted rotations) and the
    row-weighted model of ``study.calibration`` (stated σ), which carry no robot.
    """

    @property
    def names(self) -> tuple[str, ...]: ...  # noqa: D102

    @property
    def n(self) -> int: ...  # noqa: D102

    def positions(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, c): the outputs predicted for poses q and x (n,)."""
        ...

    def jacobians(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, c, n): their derivatives with respect to x."""
        ...

    def at(self, q: np.ndarray) -> AtPoses:
        """The model at fixed poses q."""
        ...

    def batch(self, q: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        """A function mapping parameter sets (P, n) to outputs (P, N, c), for the GA."""
        ...


@runtime_checkable
class KinematicModel(FitModel, Protocol):
    """A parameter vector x (shape (n,)) and the measurements it predicts at poses q.

    A :class:`FitModel` (``names``, ``n``, ``positions``, ``jacobians``, ``at``, ``batch``;
    for it the outputs are the k measured numbers of a pose) with what a robot's model adds.

    Attributes:
        robot: the robot modelled.
        kind: ``"dh"`` or ``"complete"`` (a D-H table's), ``"serial"`` (a chain's placements).
        measurement_frame: ``"known"`` or ``"unknown"``.
        tool_point: ``"known"`` or ``"unknown"``.
        base_in_measurement: (4, 4), the base frame in the measuring device's frame at x = 0.
        tool_in_flange: (4, 4), the measured point's frame in D-H frame 6 at x = 0.
        names: the n parameter names.
        units: the n units (``"m"`` or ``"rad"``).
        is_angle: shape (n,) bool.
        n: the number of parameters.
    """

    @property
    def robot(self) -> Robot: ...  # noqa: D102

    @property
    def kind(self) -> str: ...  # noqa: D102

    @property
    def measurement_frame(self) -> str: ...  # noqa: D102

    @property
    def tool_point(self) -> str: ...  # noqa: D102

    @property
    def base_in_measurement(self) -> np.ndarray: ...  # noqa: D102

    @property
    def tool_in_flange(self) -> np.ndarray: ...  # noqa: D102

    @property
    def units(self) -> tuple[str, ...]: ...  # noqa: D102

    @property
    def is_angle(self) -> np.ndarray: ...  # noqa: D102

    def prior_sigma(self, length_m: float, angle_rad: float) -> np.ndarray:
        """Shape (n,): the prior sigma of each parameter, in its own unit."""
        ...

    def links(self, x: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """The six link transforms (4, 4) and the tool in D-H frame 6 (4, 4), for x."""
        ...

    def pinocchio_model(self, x: np.ndarray) -> pin.Model:
        """A Pinocchio model of the robot with parameters x."""
        ...

    def measurement_frame_pose(self, x: np.ndarray) -> np.ndarray:
        """(4, 4): the robot's base frame in the measuring device's frame, for x."""
        ...

    def offsets(self, x: np.ndarray) -> DHOffsets | None:
        """The D-H offsets in x (``dh`` model), else None."""
        ...

    def describe(self) -> dict[str, Any]:
        """What the model is, as ``parameters.json`` stores it."""
        ...


@runtime_checkable
class WithPrior(Protocol):
    """A model that may carry a prior on its parameters: the MAP fit's (``map_sigma``).

    :class:`~study.models.CompliantModel`, :class:`~study.models.HarmonicModel`,
    :class:`~study.models.DriftModel` and the chain models declare it; ``map_sigma()``
    None means no prior (a least-squares fit).
    """

    def map_sigma(self) -> np.ndarray | None:
        """Shape (n,): each parameter's prior σ (inf: free), or None without a prior."""
        ...


@runtime_checkable
class WithTermPrior(Protocol):
    """A model whose own terms carry a prior inside the least-squares fit (``term_prior_sigma``).

    The least-squares path fits the identifiable parameters free; a term that the rows
    can fit with cancelling amplitudes (a joint's angle harmonics over a joint range far
    short of a turn) is held by this prior instead, as Tikhonov rows weighed against
    :data:`study.calibration.MAP_NOISE_M`. :class:`~study.models.HarmonicModel` declares
    it (:data:`~study.models.HARMONIC_PRIOR` on each amplitude); every
    :class:`~study.models.Extension` passes its wrapped model's on.
    """

    def term_prior_sigma(self) -> np.ndarray:
        """Shape (n,): each parameter's prior σ in the least-squares fit (inf: free)."""
        ...


@runtime_checkable
class WithInputs(Protocol):
    """A model whose poses are more than the joint angles: ``inputs(q, payload_kg)``.

    :class:`~study.models.CompliantModel` (the payload a column of its poses) and
    :class:`~study.models.HarmonicModel` (its base's inputs) declare it.
    """

    def inputs(self, q: np.ndarray, payload_kg: np.ndarray) -> np.ndarray:
        """The model's poses for joint angles q (N, d) and payloads (N,), kg."""
        ...
