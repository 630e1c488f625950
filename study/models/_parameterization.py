"""The one model family: :class:`BaseParameterization`, which every parameterization implements.

A parameterization is a parameter vector x (shape (n,)) and the measured point it
predicts, P(q, x) = base_in_measurement · E_frame · (the arm's chain, with its errors)
· tool_in_flange · marker. Its members differ only in the arm's errors:

- :class:`~study.models.Parameterization` (``_dh_parameterization.py``): the errors of a
  robot's six-row D-H table (``dh``: the 24 D-H offsets; ``complete``: a 6-D error after
  every link and on the tool), and its compiled D-H kernel;
- :class:`~study.models.ChainParameterization` (``_chain_parameterization.py``): a 6-D
  error on every joint placement of any chain, batched over the rows in NumPy;
- :class:`~study.models.ChainDHParameterization`: the D-H offsets of a chain's derived
  table, any length.

What they share is written here once: the measurement frame (6 parameters, last, a
correction of the Kabsch start :func:`start_frame`) and the marker (3 parameters after
the arm's, in the tool frame), the names, units and angle mask, the search scales
(:meth:`~BaseParameterization.prior_sigma`), the CasADi graph of the measured point and
its Jacobian, the NumPy batch of the GA, the Pinocchio model and the description that
``parameters.json`` stores. A member writes its arm's parameters
(:meth:`~BaseParameterization.arm_parameters`), its chain
(:meth:`~BaseParameterization.pose_entries`) and its links
(:meth:`~BaseParameterization.links`).

Example:
    >>> from study import load_robot
    >>> from study.models import ChainParameterization, Parameterization
    >>> dh, chain = Parameterization(load_robot("ur5"), "dh"), ChainParameterization(load_robot("ur5"))
    >>> isinstance(dh, BaseParameterization), isinstance(chain, BaseParameterization)
    (True, True)
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from study.errors import ConfigError, IdentificationError
from study.kinematics import (
    CASADI,
    MATRIX,
    NUMPY,
    Math,
    Robot,
    constant,
    error_transform,
    translation,
)

from ._mapped import Mapped
from ._protocol import AtPoses

if TYPE_CHECKING:
    import casadi as ca

Batch = Callable[[np.ndarray], np.ndarray]

ERROR_AXES = ("dx_m", "dy_m", "dz_m", "rx_rad", "ry_rad", "rz_rad")
TOOL_POINT_SIGMA_M = 0.1
FRAME_SIGMA = (0.01, np.deg2rad(1.0))  # m, rad: after the Kabsch start
MARKER_NAMES = ("tool_x_m", "tool_y_m", "tool_z_m")
FRAME_NAMES = tuple(f"frame_{axis}" for axis in ERROR_AXES)


class BaseParameterization(ABC):
    """A parameter vector x and the measured point it predicts, P(q, x) (module docstring).

    Implements :class:`study.models.KinematicModel` with its members' arm parameters.

    Args:
        robot: the robot modelled.
        measurement_frame: ``"known"`` or ``"unknown"`` (6 frame parameters, last).
        tool_point: ``"known"`` or ``"unknown"`` (3 marker parameters after the arm's,
            unless the arm's own tool error holds the marker: :meth:`holds_marker`).
        base_in_measurement: (4, 4) the base frame in the device's frame at x = 0
            (default identity: positions are measured in the base frame).
        tool_in_flange: (4, 4) the measured point's frame at x = 0.

    Raises:
        ConfigError: a frame or tool setting other than ``known`` or ``unknown``.
    """

    kind: str

    def __init__(
        self,
        robot: Robot,
        measurement_frame: str,
        tool_point: str,
        base_in_measurement: np.ndarray | None,
        tool_in_flange: np.ndarray,
    ):
        for key, value in (("measurement_frame", measurement_frame), ("tool_point", tool_point)):
            if value not in ("known", "unknown"):
                raise ConfigError(f"{key} {value!r}: expected 'known' or 'unknown'")
        self.robot = robot
        self.measurement_frame, self.tool_point = measurement_frame, tool_point
        self.base_in_measurement = (
            np.eye(4) if base_in_measurement is None else np.asarray(base_in_measurement, float)
        )
        self.tool_in_flange = tool_in_flange
        names, is_angle = self.arm_parameters()
        #: The index of the marker's first parameter in x, or None (no marker parameters).
        self.marker_index = None
        if tool_point == "unknown" and not self.holds_marker():
            self.marker_index = len(names)
            names, is_angle = [*names, *MARKER_NAMES], [*is_angle, False, False, False]
        if measurement_frame == "unknown":
            names += FRAME_NAMES
            is_angle += [axis.endswith("_rad") for axis in ERROR_AXES]
        self.names = tuple(names)
        self.units = tuple("rad" if angle else "m" for angle in is_angle)
        self.is_angle = np.array(is_angle)
        self.n = len(names)
        self._functions: tuple[ca.Function, ca.Function] | None = None
        self._joint_function: ca.Function | None = None

    # --- what a member writes ---------------------------------------------------------
    @abstractmethod
    def arm_parameters(self) -> tuple[list[str], list[bool]]:
        """The arm's parameter names and whether each is an angle (before marker and frame)."""

    def holds_marker(self) -> bool:
        """Whether the arm's own parameters hold the marker (no 3 marker parameters then)."""
        return False

    @abstractmethod
    def pose_entries(self, x: Any, q: Any, cq: Any, sq: Any, math: Math) -> list[list[Any]]:
        """The measured pose (3 x 4 nested list) for parameters x and joint values q.

        Args:
            x: n entries (NumPy arrays of a batch shape, or CasADi symbols).
            q: the joint values' entries, rad (m for a prismatic joint).
            cq: their cosines.
            sq: their sines.
            math: :data:`study.kinematics.NUMPY` or :data:`study.kinematics.CASADI`.
        """

    @abstractmethod
    def links(self, x: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """The link transforms (4, 4) with their errors, and the measured point's frame (4, 4)."""

    @abstractmethod
    def axis_offsets(self) -> list[str]:
        """The names of each joint's offset along its own axis (its encoder's zero)."""

    # --- the shared ends of the chain -------------------------------------------------
    def frame_factors(self, x: Any, math: Math) -> list[Any]:
        """The factors before the arm: the frame's 6-D error if the frame is unknown, else none."""
        if self.measurement_frame == "known":
            return []
        return [error_transform([x[self.n - 6 + i] for i in range(6)], math)]

    def marker_factors(self, x: Any) -> list[Any]:
        """The factor after the tool: the marker's translation if it has parameters, else none."""
        k = self.marker_index
        return [] if k is None else [translation(x[k], x[k + 1], x[k + 2])]

    def marker_frame(self, x: np.ndarray, tool: np.ndarray) -> np.ndarray:
        """(4, 4): ``tool`` moved to the marker of x (itself without marker parameters)."""
        k = self.marker_index
        return tool if k is None else tool @ MATRIX.matrix(translation(*x[k : k + 3]))

    def start(self) -> Any:
        """The chain's first factor: the base in the device's frame, 3 x 4 entries."""
        return constant(self.base_in_measurement)[:3]

    # --- evaluation -------------------------------------------------------------------
    def symbolic_pose(self) -> tuple[ca.SX, ca.SX, list[list[ca.SX]]]:
        """CasADi symbols q (n_joints), x (n) and the measured pose's entries (3 x 4) in them."""
        import casadi as ca  # on use (CasADi's import, 0.015 s, is not every command's)

        n_q = self.robot.n_joints
        q, x = ca.SX.sym("q", n_q), ca.SX.sym("x", self.n)
        cq = [ca.cos(q[j]) for j in range(n_q)]
        sq = [ca.sin(q[j]) for j in range(n_q)]
        return q, x, self.pose_entries(x, [q[j] for j in range(n_q)], cq, sq, CASADI)

    def symbolic(self) -> tuple[ca.Function, ca.Function]:
        """CasADi's ``measured_point(q, x)`` (3,) and its Jacobian (3, n), built once."""
        import casadi as ca

        if self._functions is None:
            q, x, pose = self.symbolic_pose()
            point = ca.vertcat(*[pose[i][3] for i in range(3)])
            self._functions = (
                ca.Function("measured_point", [q, x], [point]),
                ca.Function("measured_point_jacobian", [q, x], [ca.jacobian(point, x)]),
            )
        return self._functions

    def jacobians_with_joints(self, q: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(∂P/∂x (N, 3, n), ∂P/∂q (N, 3, n_joints))`` at poses q (N, n_joints), exact.

        The derivatives of the same written chain as the positions' (CasADi's graph, built
        once) with respect to x and to the joint values (rad; m for a prismatic joint),
        both from one evaluation mapped over the rows (:class:`~study.models._mapped.Mapped`):
        the graph shares the chain's products, so it costs about as much as ∂P/∂x alone.
        """
        import casadi as ca

        if self._joint_function is None:
            q_sym, x_sym, pose = self.symbolic_pose()
            point = ca.vertcat(*[pose[i][3] for i in range(3)])
            both = ca.jacobian(point, ca.vertcat(x_sym, q_sym))
            self._joint_function = ca.Function("jacobians_with_joints", [q_sym, x_sym], [both])
        q = np.atleast_2d(np.asarray(q, dtype=float))
        out = Mapped(self._joint_function, q)(np.asarray(x, dtype=float))
        out = out.reshape(3, q.shape[0], self.n + self.robot.n_joints).transpose(1, 0, 2)
        return out[:, :, : self.n], out[:, :, self.n :]

    def casadi_at(self, q: np.ndarray) -> AtPoses:
        """The model at poses q (N, n_joints) through its CasADi graph, each side mapped once.

        Each side is prepared at its first call: a single ``positions`` or ``jacobians``
        call pays for its own side only.
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        position_map = cache(lambda: Mapped(self.symbolic()[0], q))
        jacobian_map = cache(lambda: Mapped(self.symbolic()[1], q))

        def jacobians(x: np.ndarray) -> np.ndarray:
            return jacobian_map()(x).reshape(3, q.shape[0], self.n).transpose(1, 0, 2)

        return AtPoses(lambda x: position_map()(x).T, jacobians)

    def at(self, q: np.ndarray) -> AtPoses:
        """The model at fixed poses q (N, n_joints): what depends on q alone is done once."""
        return self.casadi_at(q)

    def positions(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 3): the measured points predicted for q (N, n_joints) and x (n,), m."""
        return self.at(q).positions(x)

    def jacobians(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 3, n): ∂P/∂x."""
        return self.at(q).jacobians(x)

    def numpy_batch(self, q: np.ndarray, rows: Callable[[list[list[Any]]], list[Any]]) -> Batch:
        """Parameter sets (P, n) to the entries ``rows(pose)`` stacked, (P, N, k), in NumPy.

        The joint trigonometry is computed once here and shared by every call.
        """
        q = np.atleast_2d(q)
        qs = [q[None, :, j] for j in range(q.shape[1])]
        cq, sq = [np.cos(v) for v in qs], [np.sin(v) for v in qs]

        def evaluate(x: np.ndarray) -> np.ndarray:
            x = np.atleast_2d(x)
            pose = self.pose_entries([x[:, i, None] for i in range(self.n)], qs, cq, sq, NUMPY)
            entries = rows(pose)
            out = np.empty((x.shape[0], q.shape[0], len(entries)))
            for k, value in enumerate(entries):
                out[..., k] = value
            return out

        return evaluate

    def batch(self, q: np.ndarray) -> Batch:
        """A function mapping parameter sets (P, n) to positions (P, N, 3), for the GA."""
        return self.numpy_batch(q, lambda pose: [pose[i][3] for i in range(3)])

    # --- what the parameters mean -----------------------------------------------------
    def prior_sigma(self, length_m: float, angle_rad: float) -> np.ndarray:
        """Shape (n,): the search scale of each parameter, in its own unit.

        The arm's errors get ``length_m`` or ``angle_rad``; the marker's lengths (and a
        tool error's, when it holds the marker) :data:`TOOL_POINT_SIGMA_M`; the frame's
        :data:`FRAME_SIGMA`.
        """
        sigma = np.where(self.is_angle, angle_rad, length_m)
        for i, name in enumerate(self.names):
            if name.startswith("tool_") and self.tool_point == "unknown" and name.endswith("_m"):
                sigma[i] = TOOL_POINT_SIGMA_M
            if name.startswith("frame_"):
                sigma[i] = FRAME_SIGMA[1] if self.is_angle[i] else FRAME_SIGMA[0]
        return sigma

    def registration(self) -> list[str]:
        """The names of the frame's and the marker's parameters (:func:`registration_names`)."""
        return registration_names(self.names)

    def offsets(self, x: np.ndarray) -> Any:
        """The D-H offsets of a six-row table in x, else None (the default)."""
        return None

    def pinocchio_model(self, x: np.ndarray) -> pin.Model:
        """A Pinocchio model of the robot with parameters x (its tool frame = the measured point)."""
        links, tool = self.links(x)
        return self.robot.model_with_links(links, tool)

    def measurement_frame_pose(self, x: np.ndarray) -> np.ndarray:
        """(4, 4): the robot's base frame in the measuring device's frame, for x."""
        if self.measurement_frame == "known":
            return self.base_in_measurement.copy()
        return self.base_in_measurement @ error_transform(x[self.n - 6 :], MATRIX)

    def describe(self) -> dict[str, Any]:
        """What the model is, as ``parameters.json`` stores it."""
        return {
            "kind": self.kind,
            "measurement_frame": self.measurement_frame,
            "tool_point": self.tool_point,
            "n_parameters": self.n,
        }


def registration_names(names: Sequence[str]) -> list[str]:
    """The frame's parameters and the marker's lengths among ``names``, in their order.

    The marker's: ``tool_*_m`` (a complete model's tool error holds the marker in its
    translations).
    """
    return [
        name
        for name in names
        if name.startswith("frame_") or (name.startswith("tool_") and name.endswith("_m"))
    ]


def start_frame(robot: Robot, measurements: Any, measurement_frame: str) -> np.ndarray | None:
    """The measurement frame's start: the Kabsch fit of the nominal tool points, if unknown.

    Args:
        robot: the robot (its nominal ``tool_position``).
        measurements: a :class:`study.measurements.Measurements` (``q``, ``positions_m``,
            ``source``).
        measurement_frame: ``"known"`` (None: no start) or ``"unknown"``.

    Raises:
        IdentificationError: points too few or on one line for the Kabsch start (naming
            the file).
    """
    if measurement_frame != "unknown":
        return None
    try:
        return kabsch(robot.tool_position(measurements.q), measurements.positions_m)
    except IdentificationError as error:
        raise IdentificationError(f"{measurements.source}: {error}") from None


#: Kabsch refuses point sets whose second-largest spread is below this fraction of the
#: largest (m/m): the points then lie on a line, about which any rotation fits.
KABSCH_MIN_SPREAD = 1e-6


def kabsch(points_from: np.ndarray, points_to: np.ndarray) -> np.ndarray:
    """(4, 4) rigid transform T minimising |T · points_from − points_to| (both (N, 3)).

    Raises:
        IdentificationError: fewer than 3 distinct points, or points on one line (in
            either set): the rotation is then not fixed.
    """
    for label, points in (("nominal tool", points_from), ("measured", points_to)):
        distinct = len(np.unique(np.round(points, 12), axis=0))
        spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
        if distinct < 3 or spread[1] <= KABSCH_MIN_SPREAD * spread[0]:
            shape = f"are only {distinct} distinct points" if distinct < 3 else "lie on one line"
            raise IdentificationError(
                f"the measurement frame's start (a Kabsch alignment) needs at least 3 points not on "
                f"one line; the {label} points {shape}: measure more varied configurations"
            )
    mean_from, mean_to = points_from.mean(axis=0), points_to.mean(axis=0)
    h = (points_from - mean_from).T @ (points_to - mean_to)
    u, _, vt = np.linalg.svd(h)
    flip = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))])
    rotation = vt.T @ flip @ u.T
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rotation, mean_to - rotation @ mean_from
    return out
