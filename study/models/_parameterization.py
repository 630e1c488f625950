"""What a calibration fits: a parameter vector, its names, units, prior and kinematics.

Two models of the arm, each optionally with an unknown measurement frame and tool point:

``dh`` (the paper's): the 24 modified-D-H offsets Δα, Δa, Δθ, Δd.
``complete``: a 6-D error (3 translations, 3 small rotations) after every nominal D-H
link and on the tool frame, 42 parameters. Its residual with no noise is zero on a
real robot, whose parallel joints 2-4 are a few mrad off parallel: a tilt that plain D-H
offsets cannot express. The identifiability analysis reduces it to what the data see.

Measured points are ``base_in_measurement · tool_in_base · tool_point``. With
``measurement_frame="unknown"`` the frame (6 parameters, as a correction of an initial
Kabsch alignment) is identified; with ``tool_point="unknown"`` the measured point on the
flange (3 parameters) is too.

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

from collections.abc import Callable
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np

from study.errors import ConfigError, IdentificationError
from study.kinematics import (
    CASADI,
    KINDS,
    MATRIX,
    N_JOINTS,
    NUMPY,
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
    translation,
)

from ._mapped import Mapped
from ._placed import Placed
from ._protocol import AtPoses

if TYPE_CHECKING:
    import casadi as ca

Batch = Callable[[np.ndarray], np.ndarray]

KINDS_OF_MODEL = ("dh", "complete")
ERROR_AXES = ("dx_m", "dy_m", "dz_m", "rx_rad", "ry_rad", "rz_rad")
TOOL_POINT_SIGMA_M = 0.1
FRAME_SIGMA = (0.01, np.deg2rad(1.0))  # m, rad: after the Kabsch start


def _names_and_units(kind: str, measurement_frame: str, tool_point: str) -> tuple[list, list]:
    names, units = [], []
    if kind == "dh":
        names += parameter_names()
        units += ["rad" if k in ("alpha", "theta") else "m" for k in KINDS for _ in range(N_JOINTS)]
        if tool_point == "unknown":
            names += ["tool_x_m", "tool_y_m", "tool_z_m"]
            units += ["m"] * 3
    else:
        for owner in [f"joint{j + 1}" for j in range(N_JOINTS)] + ["tool"]:
            names += [f"{owner}_{axis}" for axis in ERROR_AXES]
            units += [axis.rsplit("_", 1)[1] for axis in ERROR_AXES]
    if measurement_frame == "unknown":
        names += [f"frame_{axis}" for axis in ERROR_AXES]
        units += [axis.rsplit("_", 1)[1] for axis in ERROR_AXES]
    return names, units


class Parameterization(Placed):
    """A parameter vector x and the measured point it predicts, P(q, x).

    Implements :class:`study.models.KinematicModel`.

    Args:
        robot: a :class:`study.kinematics.Robot`.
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
        for key, value in (("measurement_frame", measurement_frame), ("tool_point", tool_point)):
            if value not in ("known", "unknown"):
                raise ConfigError(f"{key} {value!r}: expected 'known' or 'unknown'")
        if robot.dh is None:  # the typed D-H models need the robot's six-row D-H table
            raise ConfigError(
                f"{robot.spec.source}: robot {robot.name!r} has no six-row revolute D-H table; "
                "its models are study.models.model_family(robot)'s"
            )
        self.robot, self.kind = robot, kind
        self.measurement_frame, self.tool_point = measurement_frame, tool_point
        self.base_in_measurement = (
            np.eye(4) if base_in_measurement is None else np.asarray(base_in_measurement, float)
        )
        tool = np.eye(4)
        if tool_point_m is not None:
            tool[:3, 3] = tool_point_m
        self.tool_in_flange = robot.tool_in_flange @ tool
        names, units = _names_and_units(kind, measurement_frame, tool_point)
        self.names, self.units = tuple(names), tuple(units)
        self.is_angle = np.array([u == "rad" for u in units])
        self.n = len(names)
        self._functions: tuple[ca.Function, ca.Function] | None = None
        self._pose_functions: tuple[ca.Function, ca.Function] | None = None

    # --- the model, on entries --------------------------------------------------------
    def pose_entries(self, x: Any, cq: Any, sq: Any, math: Math) -> list[list[Any]]:
        """The measured tool pose (3 x 4 nested list) for parameters x and joint trigonometry.

        Args:
            x: n entries (NumPy arrays of a batch shape, or CasADi symbols).
            cq: 6 entries, the cosines of the joint angles.
            sq: 6 entries, their sines.
            math: :data:`study.kinematics.NUMPY` or :data:`study.kinematics.CASADI`.

        Returns:
            Three rows of four entries: the rotation and the measured point, m.
        """
        table = self.robot.dh.to_vector()
        before = []
        if self.measurement_frame == "unknown":
            before.append(error_transform([x[self.n - 6 + i] for i in range(6)], math))
        links = [before]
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
        end = [constant(self.tool_in_flange)]
        if self.kind == "dh" and self.tool_point == "unknown":
            k = 4 * N_JOINTS
            end.append(translation(x[k], x[k + 1], x[k + 2]))
        elif self.kind == "complete":
            end.append(error_transform([x[36 + i] for i in range(6)], math))
        return chain(links, math, constant(self.base_in_measurement)[:3], end)

    def symbolic_pose(self) -> tuple[ca.SX, ca.SX, list[list[ca.SX]]]:
        """CasADi symbols q (6), x (n) and the measured pose's entries (3 x 4) in them."""
        import casadi as ca  # on use (CasADi's import, 0.015 s, is not every command's)

        q, x = ca.SX.sym("q", N_JOINTS), ca.SX.sym("x", self.n)
        cq = [ca.cos(q[j]) for j in range(N_JOINTS)]
        sq = [ca.sin(q[j]) for j in range(N_JOINTS)]
        return q, x, self.pose_entries(x, cq, sq, CASADI)

    def _casadi(self) -> tuple[ca.Function, ca.Function]:
        if self._functions is None:
            import casadi as ca

            q, x, pose = self.symbolic_pose()
            position = ca.vertcat(*[pose[i][3] for i in range(3)])
            self._functions = (
                ca.Function("measured_point", [q, x], [position]),
                ca.Function("measured_point_jacobian", [q, x], [ca.jacobian(position, x)]),
            )
        return self._functions

    def _numpy_batch(self, q: np.ndarray, rows: Callable[[list[list[Any]]], list[Any]]) -> Batch:
        """Parameter sets (P, n) to the entries ``rows(pose)`` stacked, (P, N, k), in NumPy."""
        cq = [np.cos(q[None, :, j]) for j in range(N_JOINTS)]
        sq = [np.sin(q[None, :, j]) for j in range(N_JOINTS)]

        def evaluate(x: np.ndarray) -> np.ndarray:
            x = np.atleast_2d(x)
            pose = self.pose_entries([x[:, i, None] for i in range(self.n)], cq, sq, NUMPY)
            entries = rows(pose)
            out = np.empty((x.shape[0], q.shape[0], len(entries)))
            for k, value in enumerate(entries):
                out[..., k] = value
            return out

        return evaluate

    # --- evaluation -------------------------------------------------------------------
    def _plain_dh(self) -> bool:
        """The 24 D-H offsets alone: tool point and frame known, points in the base frame."""
        return (
            self.kind == "dh"
            and self.tool_point == "known"
            and self.measurement_frame == "known"
            and np.allclose(self.base_in_measurement, np.eye(4))
        )

    def positions(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 3): the measured points predicted for q (N, 6) and x (n,), m."""
        return self.at(q).positions(x)

    def jacobians(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 3, n): ∂P/∂x (geometric for the plain D-H model, else by CasADi).

        The geometric D-H Jacobian is checked against CasADi's in the tests.
        """
        return self.at(q).jacobians(x)

    def at(self, q: np.ndarray) -> AtPoses:
        """The model at fixed poses q (N, 6): what depends on q alone is done once.

        Fits evaluate the same poses many times: the joint trigonometry (and for the
        CasADi models the mapped functions) are made here, not at every call.
        """
        return _at_poses(self, np.atleast_2d(np.asarray(q, dtype=float)))

    def batch(self, q: np.ndarray) -> Batch:
        """A function mapping parameter sets (P, n) to positions (P, N, 3), for the GA.

        The joint trigonometry is computed once here and shared by every call.
        """
        q = np.atleast_2d(q)
        if self._plain_dh():
            return _dh_batch(self.robot.dh, q, self.tool_in_flange[:3, 3])
        return self._numpy_batch(q, lambda pose: [pose[i][3] for i in range(3)])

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
        return self._numpy_batch(np.atleast_2d(q), _point_and_rotation)

    # --- what the parameters mean -----------------------------------------------------
    def prior_sigma(self, length_m: float, angle_rad: float) -> np.ndarray:
        """Shape (n,): the prior sigma of each parameter, in its own unit."""
        sigma = np.where(self.is_angle, angle_rad, length_m)
        for i, name in enumerate(self.names):
            if name.startswith("tool_") and self.tool_point == "unknown" and name.endswith("_m"):
                sigma[i] = TOOL_POINT_SIGMA_M
            if name.startswith("frame_"):
                sigma[i] = FRAME_SIGMA[1] if self.is_angle[i] else FRAME_SIGMA[0]
        return sigma

    def links(self, x: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """The six link transforms (4, 4) and the tool in D-H frame 6 (4, 4), for x."""
        x = np.asarray(x, float)
        links = []
        table = self.robot.dh.to_vector()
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
        tool = self.tool_in_flange.copy()
        if self.kind == "complete":
            tool = tool @ error_transform(x[36:42], MATRIX)
        elif self.tool_point == "unknown":
            tool = tool @ MATRIX.matrix(translation(*x[24:27]))
        return links, tool

    def offsets(self, x: np.ndarray) -> DHOffsets | None:
        """The D-H offsets in x (``dh`` model), else None."""
        return DHOffsets.from_vector(np.asarray(x)[:24]) if self.kind == "dh" else None

    def describe(self) -> dict[str, Any]:
        """What the model is, as ``parameters.json`` stores it."""
        return {
            "kind": self.kind,
            "measurement_frame": self.measurement_frame,
            "tool_point": self.tool_point,
            "n_parameters": self.n,
        }


def _point_and_rotation(pose: list[list[Any]]) -> list[Any]:
    """The measured point's 3 entries, then the rotation's 9, row-major."""
    return [pose[i][3] for i in range(3)] + [pose[i][j] for i in range(3) for j in range(3)]


def _at_poses(model: Parameterization, q: np.ndarray) -> AtPoses:
    # Each side is prepared at its first call: a single positions() or jacobians() call
    # (Parameterization.positions, .jacobians) pays for its own side only.
    if model._plain_dh():
        tool = model.tool_in_flange[:3, 3]
        batch = cache(lambda: _dh_batch(model.robot.dh, q, tool))
        trig = cache(lambda: (np.cos(q.T), np.sin(q.T)))
        return AtPoses(
            lambda x: batch()(np.asarray(x, float)[None])[0],
            lambda x: tool_point_jacobians(model.robot.dh, q, x, tool, trig()),
        )
    position_map = cache(lambda: Mapped(model._casadi()[0], q))
    jacobian_map = cache(lambda: Mapped(model._casadi()[1], q))

    def jacobians(x: np.ndarray) -> np.ndarray:
        return jacobian_map()(x).reshape(3, q.shape[0], model.n).transpose(1, 0, 2)

    return AtPoses(lambda x: position_map()(x).T, jacobians)


def _dh_batch(table: DHTable, q: np.ndarray, tool_point_m: np.ndarray) -> Batch:
    """The D-H batch of the compiled kernel (its NumPy backend where no compiler works)."""
    return batched_fk(table, q, tool_point_m).positions


def _numeric_dh(alpha: float, a: float, theta: float, d: float) -> np.ndarray:
    return link_transform(float(alpha), float(a), float(theta), float(d))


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
