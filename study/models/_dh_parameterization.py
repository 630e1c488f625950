"""The member of the model family on a robot's six-row D-H table: ``dh`` and ``complete``.

Two models of the arm, each optionally with an unknown measurement frame and tool point
(:class:`~study.models.BaseParameterization`):

``dh`` (the paper's): the 24 modified-D-H offsets Δα, Δa, Δθ, Δd.
``complete``: a 6-D error (3 translations, 3 small rotations) after every nominal D-H
link and on the tool frame, 42 parameters. Its residual with no noise is zero on a
real robot, whose parallel joints 2-4 are a few mrad off parallel: a tilt that plain D-H
offsets cannot express. The identifiability analysis reduces it to what the data see.

Measured points are ``base_in_measurement · tool_in_base · tool_point``. With
``measurement_frame="unknown"`` the frame (6 parameters, as a correction of an initial
Kabsch alignment) is identified; with ``tool_point="unknown"`` the measured point on the
flange (3 parameters; the complete model's tool error holds it) is too.

The measured point is the chain of :func:`study.kinematics.chain` on nested lists of
entries, run on NumPy arrays (the GA's population × poses batch) and on CasADi symbols
(the exact Jacobian for least squares) alike; the plain D-H model uses the compiled
kernel and the geometric Jacobian of :mod:`study.kinematics`. Tests check all of them
against Pinocchio.

Example:
    >>> from study import load_robot
    >>> model = Parameterization(load_robot("ur5"), "complete")
    >>> model.n, model.names[0], model.names[-1]
    (42, 'joint1_dx_m', 'tool_rz_rad')
"""

from __future__ import annotations

from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np

from study.errors import ConfigError
from study.kinematics import (
    KINDS,
    MATRIX,
    N_JOINTS,
    DHOffsets,
    DHTable,
    Math,
    Robot,
    batched_fk,
    chain,
    constant,
    dh_link,
    error_transform,
    link_transform,
    parameter_names,
    rot_z,
    tool_point_jacobians,
)

from ._dh_batch import DHChainAt
from ._parameterization import ERROR_AXES, BaseParameterization, Batch
from ._protocol import AtPoses

if TYPE_CHECKING:
    import casadi as ca

KINDS_OF_MODEL = ("dh", "complete")


class Parameterization(BaseParameterization):
    """The errors of a six-row D-H table and the measured point they predict, P(q, x).

    Implements :class:`study.models.KinematicModel`.

    Args:
        robot: a :class:`study.kinematics.Robot` with a six-row D-H table (``robot.dh``).
        kind: ``"dh"`` or ``"complete"``.
        base_in_measurement: (4, 4) the base frame in the measuring device's frame
            (default identity: positions are measured in the base frame).
        measurement_frame: ``"known"`` or ``"unknown"`` (then 6 frame parameters).
        tool_point: ``"known"`` (the tool frame's origin) or ``"unknown"`` (3 parameters,
            the measured point in D-H frame 6; the complete model's tool error holds it).
        tool_point_m: (3,) initial measured point in the tool frame, m.
    """

    def __init__(
        self,
        robot: Robot,
        kind: str = "dh",
        base_in_measurement: np.ndarray | None = None,
        measurement_frame: str = "known",
        tool_point: str = "known",
        tool_point_m: np.ndarray | list[float] | None = None,
    ):
        if kind not in KINDS_OF_MODEL:
            raise ConfigError(f"model {kind!r}: expected one of {', '.join(KINDS_OF_MODEL)}")
        if robot.dh is None:  # the typed D-H models need the robot's six-row D-H table
            raise ConfigError(
                f"{robot.spec.source}: robot {robot.name!r} has no six-row revolute D-H table; "
                "its models are study.models.model_family(robot)'s"
            )
        self.kind = kind
        self.table: DHTable = robot.dh
        #: The table's nominal links (4, 4), once (the complete model's Jacobian takes them).
        self.table_links = robot.link_transforms()
        tool = np.eye(4)
        if tool_point_m is not None:
            tool[:3, 3] = tool_point_m
        tool_in_flange = robot.tool_in_flange @ tool
        super().__init__(robot, measurement_frame, tool_point, base_in_measurement, tool_in_flange)
        self._pose_functions: tuple[ca.Function, ca.Function] | None = None

    def arm_parameters(self) -> tuple[list[str], list[bool]]:
        """``dh``: the 24 D-H offsets; ``complete``: a 6-D error per link and on the tool."""
        if self.kind == "dh":
            return parameter_names(), [k in ("alpha", "theta") for k in KINDS for _ in range(6)]
        owners = [f"joint{j + 1}" for j in range(N_JOINTS)] + ["tool"]
        names = [f"{owner}_{axis}" for owner in owners for axis in ERROR_AXES]
        return names, [name.endswith("_rad") for name in names]

    def holds_marker(self) -> bool:
        """The complete model's tool error holds the marker."""
        return self.kind == "complete"

    def axis_offsets(self) -> list[str]:
        """The six joints' zero offsets: Δθ (``dh``), the rotation about z (``complete``)."""
        if self.kind == "dh":
            return [f"d_theta_rad[{j}]" for j in range(N_JOINTS)]
        return [f"joint{j + 1}_rz_rad" for j in range(N_JOINTS)]

    # --- the model, on entries --------------------------------------------------------
    def pose_entries(self, x: Any, q: Any, cq: Any, sq: Any, math: Math) -> list[list[Any]]:
        """The measured tool pose (3 x 4 nested list) for parameters x and joint trigonometry.

        ``q`` is not used: each joint's rotation takes its cosine and sine.
        """
        table = self.table.to_vector()
        links = [self.frame_factors(x, math)]
        for j in range(N_JOINTS):
            if self.kind == "dh":
                alpha, a, theta, d = (
                    table[i * N_JOINTS + j] + x[i * N_JOINTS + j] for i in range(4)
                )
                factors = [dh_link(alpha, a, theta, d, math)]
            else:
                alpha, a, theta, d = (float(table[i * N_JOINTS + j]) for i in range(4))
                factors = [
                    constant(link_transform(alpha, a, theta, d)),
                    error_transform([x[6 * j + i] for i in range(6)], math),
                ]
            links.append([*factors, rot_z(cq[j], sq[j])])
        end = [constant(self.tool_in_flange), *self.marker_factors(x)]
        if self.kind == "complete":
            end.append(error_transform([x[36 + i] for i in range(6)], math))
        return chain(links, math, self.start(), end)

    # --- evaluation -------------------------------------------------------------------
    def _plain_dh(self) -> bool:
        """The 24 D-H offsets alone: tool point and frame known, points in the base frame."""
        return (
            self.kind == "dh"
            and self.tool_point == "known"
            and self.measurement_frame == "known"
            and np.allclose(self.base_in_measurement, np.eye(4))
        )

    def at(self, q: np.ndarray) -> AtPoses:
        """The model at fixed poses q (N, 6): what depends on q alone is done once.

        The plain D-H model: the compiled kernel and the geometric Jacobian (checked
        against CasADi's in the tests); else the positions by the NumPy chain (the GA's
        batch: the same written algorithm, some 25 times faster than CasADi's graph at
        12,000 rows) and the Jacobians by the geometric columns of
        :class:`~study.models._dh_batch.DHChainAt` (checked against the CasADi graph's).
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if not self._plain_dh():
            frames = cache(lambda: DHChainAt(self, q))
            chain = cache(lambda: super(Parameterization, self).batch(q))
            return AtPoses(
                lambda x: chain()(np.asarray(x, float)[None])[0],
                lambda x: frames().jacobians(np.asarray(x, float)),
            )
        tool = self.tool_in_flange[:3, 3]
        batch = cache(lambda: _dh_batch(self.table, q, tool))
        trig = cache(lambda: (np.cos(q.T), np.sin(q.T)))
        return AtPoses(
            lambda x: batch()(np.asarray(x, float)[None])[0],
            lambda x: tool_point_jacobians(self.table, q, x, tool, trig()),
        )

    def jacobians_with_joints(self, q: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(∂P/∂x (N, 3, n), ∂P/∂q (N, 3, 6))`` at poses q, from one pass of the frames.

        :class:`~study.models._dh_batch.DHChainAt`'s geometric columns (the CasADi graph's,
        :meth:`BaseParameterization.jacobians_with_joints`, to rounding).
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        return DHChainAt(self, q).jacobians_with_joints(np.asarray(x, float))

    def batch(self, q: np.ndarray) -> Batch:
        """A function mapping parameter sets (P, n) to positions (P, N, 3), for the GA.

        The plain D-H model runs the compiled kernel; the others the NumPy chain.
        """
        q = np.atleast_2d(q)
        if self._plain_dh():
            return _dh_batch(self.table, q, self.tool_in_flange[:3, 3])
        return super().batch(q)

    # --- with orientation: the measured pose as 12 numbers (position, rotation matrix) ---
    def _casadi_pose(self) -> tuple[ca.Function, ca.Function]:
        if self._pose_functions is None:
            import casadi as ca

            q, x, pose = self.symbolic_pose()
            out = ca.vertcat(*_point_and_rotation(pose))
            self._pose_functions = (
                ca.Function("measured_pose", [q, x], [out]),
                ca.Function("measured_pose_jacobian", [q, x], [ca.jacobian(out, x)]),
            )
        return self._pose_functions

    def poses(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 12): the measured point (m) and the rotation matrix (row-major), by CasADi."""
        q = np.atleast_2d(q)
        return self._casadi_pose()[0].map(q.shape[0])(q.T, np.asarray(x, float)).full().T

    def pose_jacobians(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 12, n): ∂(point, rotation)/∂x by CasADi."""
        q = np.atleast_2d(q)
        out = self._casadi_pose()[1].map(q.shape[0])(q.T, np.asarray(x, float)).full()
        return out.reshape(12, q.shape[0], self.n).transpose(1, 0, 2)

    def pose_batch(self, q: np.ndarray) -> Batch:
        """A function mapping parameter sets (P, n) to poses (P, N, 12), for the GA."""
        return self.numpy_batch(np.atleast_2d(q), _point_and_rotation)

    # --- what the parameters mean -----------------------------------------------------
    def links(self, x: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """The six link transforms (4, 4) and the tool in D-H frame 6 (4, 4), for x."""
        x = np.asarray(x, float)
        links = []
        table = self.table.to_vector()
        for j in range(N_JOINTS):
            alpha, a, theta, d = (table[i * N_JOINTS + j] for i in range(4))
            if self.kind == "dh":
                alpha, a, theta, d = (
                    table[i * N_JOINTS + j] + x[i * N_JOINTS + j] for i in range(4)
                )
                links.append(_numeric_dh(alpha, a, theta, d))
            else:
                error = error_transform(x[6 * j : 6 * j + 6], MATRIX)
                links.append(_numeric_dh(alpha, a, theta, d) @ error)
        tool = self.marker_frame(x, self.tool_in_flange.copy())
        if self.kind == "complete":
            tool = tool @ error_transform(x[36:42], MATRIX)
        return links, tool

    def offsets(self, x: np.ndarray) -> DHOffsets | None:
        """The D-H offsets in x (``dh`` model), else None."""
        return DHOffsets.from_vector(np.asarray(x)[:24]) if self.kind == "dh" else None


def _point_and_rotation(pose: list[list[Any]]) -> list[Any]:
    """The measured point's 3 entries, then the rotation's 9, row-major."""
    return [pose[i][3] for i in range(3)] + [pose[i][j] for i in range(3) for j in range(3)]


def _dh_batch(table: DHTable, q: np.ndarray, tool_point_m: np.ndarray) -> Batch:
    """The D-H batch of the compiled kernel (its NumPy backend where no compiler works)."""
    return batched_fk(table, q, tool_point_m).positions


def _numeric_dh(alpha: float, a: float, theta: float, d: float) -> np.ndarray:
    return link_transform(float(alpha), float(a), float(theta), float(d))
