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

The kinematics are written once, on nested lists of scalar entries, and run on NumPy
arrays (the GA's population × poses batch) and on CasADi symbols (the exact Jacobian
for least squares) alike. Tests check both against Pinocchio.

Example:
    >>> from study import load_robot
    >>> model = Parameterization(load_robot("ur5"), "complete")
    >>> model.n, model.names[0], model.names[-1]
    (42, 'joint1_dx_m', 'tool_rz_rad')
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from study.errors import ConfigError
from study.kinematics import KINDS, N_JOINTS, DHOffsets, parameter_names

KINDS_OF_MODEL = ("dh", "complete")
ERROR_AXES = ("dx_m", "dy_m", "dz_m", "rx_rad", "ry_rad", "rz_rad")
TOOL_POINT_SIGMA_M = 0.1
FRAME_SIGMA = (0.01, np.deg2rad(1.0))  # m, rad: after the Kabsch start


# --- kinematics on nested lists of entries (NumPy arrays or CasADi symbols) ----------
def _is_const(v, c):
    return isinstance(v, float) and v == c


def _mul(A, B):
    """Product of a (rows x 4) and a (4 x 4) nested list, skipping literal 0.0 and 1.0."""
    out = []
    for row in A:
        new_row = []
        for j in range(4):
            total = 0.0
            for k in range(4):
                a, b = row[k], B[k][j]
                if _is_const(a, 0.0) or _is_const(b, 0.0):
                    continue
                term = b if _is_const(a, 1.0) else a if _is_const(b, 1.0) else a * b
                total = term if _is_const(total, 0.0) else total + term
            new_row.append(total)
        out.append(new_row)
    return out


def _const(matrix: np.ndarray):
    return [[float(v) for v in row] for row in np.asarray(matrix, dtype=float)]


def _rz(c, s):
    return [[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]


def _ry(c, s):
    return [[c, 0.0, s, 0.0], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0], [0.0, 0.0, 0.0, 1.0]]


def _rx(c, s):
    return [[1.0, 0.0, 0.0, 0.0], [0.0, c, -s, 0.0], [0.0, s, c, 0.0], [0.0, 0.0, 0.0, 1.0]]


def _translation(x, y, z):
    return [[1.0, 0.0, 0.0, x], [0.0, 1.0, 0.0, y], [0.0, 0.0, 1.0, z], [0.0, 0.0, 0.0, 1.0]]


def error_transform(e, cos, sin):
    """Trans(dx, dy, dz) · Rz(rz) · Ry(ry) · Rx(rx) for e = (dx, dy, dz, rx, ry, rz)."""
    out = _mul(_translation(e[0], e[1], e[2]), _rz(cos(e[5]), sin(e[5])))
    out = _mul(out, _ry(cos(e[4]), sin(e[4])))
    return _mul(out, _rx(cos(e[3]), sin(e[3])))


def dh_link(alpha, a, theta, d, cos, sin):
    """Rx(alpha) Dx(a) Rz(theta) Dz(d) as a nested list."""
    out = _mul(_rx(cos(alpha), sin(alpha)), _translation(a, 0.0, 0.0))
    out = _mul(out, _rz(cos(theta), sin(theta)))
    return _mul(out, _translation(0.0, 0.0, d))


class Parameterization:
    """A parameter vector x and the measured point it predicts, P(q, x).

    Args:
        robot: a :class:`study.robot.Robot`.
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
        robot,
        kind="dh",
        base_in_measurement=None,
        measurement_frame="known",
        tool_point="known",
        tool_point_m=None,
    ):
        if kind not in KINDS_OF_MODEL:
            raise ConfigError(f"model {kind!r}: expected one of {', '.join(KINDS_OF_MODEL)}")
        for key, value in (("measurement_frame", measurement_frame), ("tool_point", tool_point)):
            if value not in ("known", "unknown"):
                raise ConfigError(f"{key} {value!r}: expected 'known' or 'unknown'")
        self.robot, self.kind = robot, kind
        self.measurement_frame, self.tool_point = measurement_frame, tool_point
        self.base_in_measurement = (
            np.eye(4) if base_in_measurement is None else np.asarray(base_in_measurement, float)
        )
        tool = np.eye(4)
        if tool_point_m is not None:
            tool[:3, 3] = tool_point_m
        self.tool_in_flange = robot.tool_in_flange @ tool
        names, units = [], []
        if kind == "dh":
            names += parameter_names()
            units += [
                "rad" if k in ("alpha", "theta") else "m" for k in KINDS for _ in range(N_JOINTS)
            ]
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
        self.names, self.units = tuple(names), tuple(units)
        self.is_angle = np.array([u == "rad" for u in units])
        self.n = len(names)
        self._functions = None

    # --- the model, on entries --------------------------------------------------------
    def _pose_entries(self, x, cq, sq, cos, sin):
        """The measured tool pose (3 x 4 nested list) for parameters x and joint trig."""
        table = self.robot.dh.to_vector()
        pose = _const(self.base_in_measurement)[:3]
        k = 0
        if self.measurement_frame == "unknown":
            frame_error = [x[self.n - 6 + i] for i in range(6)]
            pose = _mul(pose, error_transform(frame_error, cos, sin))
        for j in range(N_JOINTS):
            if self.kind == "dh":
                alpha, a, theta, d = (
                    table[i * N_JOINTS + j] + x[i * N_JOINTS + j] for i in range(4)
                )
                pose = _mul(pose, dh_link(alpha, a, theta, d, cos, sin))
            else:
                alpha, a, theta, d = (float(table[i * N_JOINTS + j]) for i in range(4))
                pose = _mul(pose, _const(_numeric_dh(alpha, a, theta, d)))
                pose = _mul(pose, error_transform([x[6 * j + i] for i in range(6)], cos, sin))
            pose = _mul(pose, _rz(cq[j], sq[j]))
        pose = _mul(pose, _const(self.tool_in_flange))
        if self.kind == "dh" and self.tool_point == "unknown":
            k = 4 * N_JOINTS
            pose = _mul(pose, _translation(x[k], x[k + 1], x[k + 2]))
        elif self.kind == "complete":
            pose = _mul(pose, error_transform([x[36 + i] for i in range(6)], cos, sin))
        return pose

    def _casadi(self):
        if self._functions is None:
            q, x = ca.SX.sym("q", N_JOINTS), ca.SX.sym("x", self.n)
            pose = self._pose_entries(
                x,
                [ca.cos(q[j]) for j in range(6)],
                [ca.sin(q[j]) for j in range(6)],
                ca.cos,
                ca.sin,
            )
            position = ca.vertcat(*[pose[i][3] for i in range(3)])
            self._functions = (
                ca.Function("measured_point", [q, x], [position]),
                ca.Function("measured_point_jacobian", [q, x], [ca.jacobian(position, x)]),
            )
        return self._functions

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

    def batch(self, q: np.ndarray):
        """A function mapping parameter sets (P, n) to positions (P, N, 3), for the GA.

        The joint trigonometry is computed once here and shared by every call.
        """
        q = np.atleast_2d(q)
        if self._plain_dh():
            return _dh_batch(self.robot.dh, q, self.tool_in_flange[:3, 3])
        cq = [np.cos(q[None, :, j]) for j in range(N_JOINTS)]
        sq = [np.sin(q[None, :, j]) for j in range(N_JOINTS)]

        def positions(x):
            x = np.atleast_2d(x)
            entries = [x[:, i, None] for i in range(self.n)]
            pose = self._pose_entries(entries, cq, sq, np.cos, np.sin)
            out = np.empty((x.shape[0], q.shape[0], 3))
            for i in range(3):
                out[..., i] = pose[i][3]
            return out

        return positions

    # --- with orientation: the measured pose as 12 numbers (position, rotation matrix) ---
    def _casadi_pose(self):
        if getattr(self, "_pose_functions", None) is None:
            q, x = ca.SX.sym("q", N_JOINTS), ca.SX.sym("x", self.n)
            trig = ([ca.cos(q[j]) for j in range(6)], [ca.sin(q[j]) for j in range(6)])
            pose = self._pose_entries(x, *trig, ca.cos, ca.sin)
            rows = [pose[i][3] for i in range(3)] + [pose[i][j] for i in range(3) for j in range(3)]
            out = ca.vertcat(*rows)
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

    def pose_batch(self, q: np.ndarray):
        """A function mapping parameter sets (P, n) to poses (P, N, 12), for the GA."""
        q = np.atleast_2d(q)
        cq = [np.cos(q[None, :, j]) for j in range(N_JOINTS)]
        sq = [np.sin(q[None, :, j]) for j in range(N_JOINTS)]

        def poses(x):
            x = np.atleast_2d(x)
            pose = self._pose_entries(
                [x[:, i, None] for i in range(self.n)], cq, sq, np.cos, np.sin
            )
            entries = [pose[i][3] for i in range(3)] + [
                pose[i][j] for i in range(3) for j in range(3)
            ]
            out = np.empty((x.shape[0], q.shape[0], 12))
            for k, value in enumerate(entries):
                out[..., k] = value
            return out

        return poses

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
                links.append(
                    _numeric_dh(alpha, a, theta, d)
                    @ _numeric(error_transform(x[6 * j : 6 * j + 6], np.cos, np.sin))
                )
        tool = self.tool_in_flange.copy()
        if self.kind == "complete":
            tool = tool @ _numeric(error_transform(x[36:42], np.cos, np.sin))
        elif self.tool_point == "unknown":
            tool = tool @ _numeric(_translation(*x[24:27]))
        return links, tool

    def pinocchio_model(self, x: np.ndarray):
        """A Pinocchio model of the robot with parameters x (its tool frame = the measured point)."""
        links, tool = self.links(x)
        return self.robot.model_with_links(links, tool)

    def measurement_frame_pose(self, x: np.ndarray) -> np.ndarray:
        """(4, 4): the robot's base frame in the measuring device's frame, for x."""
        if self.measurement_frame == "known":
            return self.base_in_measurement.copy()
        return self.base_in_measurement @ _numeric(error_transform(x[self.n - 6 :], np.cos, np.sin))

    def offsets(self, x: np.ndarray) -> DHOffsets | None:
        """The D-H offsets in x (``dh`` model), else None."""
        return DHOffsets.from_vector(np.asarray(x)[:24]) if self.kind == "dh" else None

    def describe(self) -> dict:
        return {
            "kind": self.kind,
            "measurement_frame": self.measurement_frame,
            "tool_point": self.tool_point,
            "n_parameters": self.n,
        }


@dataclass(frozen=True)
class AtPoses:
    """A model at fixed poses: ``positions(x)`` (N, k) and ``jacobians(x)`` (N, k, n).

    Made by ``model.at(q)`` (:meth:`Parameterization.at` and the wrappers' ``at``).
    """

    positions: Callable[[np.ndarray], np.ndarray]
    jacobians: Callable[[np.ndarray], np.ndarray]


def _at_poses(model: Parameterization, q: np.ndarray) -> AtPoses:
    # Each side is prepared at its first call: a single positions() or jacobians() call
    # (Parameterization.positions, .jacobians) pays for its own side only.
    if model._plain_dh():
        tool = model.tool_in_flange[:3, 3]
        batch = cache(lambda: _dh_batch(model.robot.dh, q, tool))
        trig = cache(lambda: (np.cos(q.T), np.sin(q.T)))
        return AtPoses(
            lambda x: batch()(np.asarray(x, float)[None])[0],
            lambda x: _dh_jacobians(model.robot.dh, q, x, tool, trig()),
        )
    columns = np.ascontiguousarray(q.T)
    position_map = cache(lambda: model._casadi()[0].map(q.shape[0]))
    jacobian_map = cache(lambda: model._casadi()[1].map(q.shape[0]))

    def jacobians(x):
        out = jacobian_map()(columns, np.asarray(x, float)).full()
        return out.reshape(3, q.shape[0], model.n).transpose(1, 0, 2)

    return AtPoses(lambda x: position_map()(columns, np.asarray(x, float)).full().T, jacobians)


def _dh_batch(table, q, tool_point_m):
    """The fastest D-H batch available: the compiled path of :mod:`study.fastfk`, else NumPy."""
    try:
        from study.kinematics import batched_fk

        return batched_fk(table, q, tool_point_m).positions
    except ImportError:  # pragma: no cover - the fast path is optional
        from study.kinematics import batched_tool_positions

        return lambda x: batched_tool_positions(table, q, x, tool_point_m)


def _dh_jacobians(
    table, q: np.ndarray, x: np.ndarray, tool_point_m: np.ndarray, trig=None
) -> np.ndarray:
    """Shape (N, 3, 24): ∂P/∂x of the plain D-H chain, geometrically (exact, vectorised over poses).

    Joint j moves the frame A (after joint j-1) by Rx(α) Dx(a) Rz(θ) Dz(d) Rz(q): the tool
    point P turns about A's x axis through A's origin (α), slides along it (a), turns about
    the axis z_C through o_C = o_A + a·x_A (θ) and slides along z_C (d). Frame axes are
    kept as (3, N) arrays, one column per pose. ``trig``: (cos q.T, sin q.T), each (6, N),
    if the caller has them.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    p = table.to_vector() + np.asarray(x, dtype=float)
    alpha, a, theta, d = (p[k * N_JOINTS : (k + 1) * N_JOINTS] for k in range(4))
    n = q.shape[0]
    cq, sq = trig if trig is not None else (np.cos(q.T), np.sin(q.T))  # (6, N)
    ex, ey, ez = (np.repeat(np.eye(3)[:, [k]], n, axis=1) for k in range(3))
    origin = np.zeros((3, n))
    frames = []  # per joint: x_A, o_A, z_C, o_C
    for j in range(N_JOINTS):
        c, s = np.cos(alpha[j]), np.sin(alpha[j])
        y_b, z_b = c * ey + s * ez, c * ez - s * ey
        o_c = origin + a[j] * ex
        frames.append((ex, origin, z_b, o_c))
        c, s = np.cos(theta[j]), np.sin(theta[j])
        x_d, y_d = c * ex + s * y_b, c * y_b - s * ex
        origin = o_c + d[j] * z_b
        c, s = cq[j], sq[j]
        ex, ey, ez = c * x_d + s * y_d, c * y_d - s * x_d, z_b
    point = origin + tool_point_m[0] * ex + tool_point_m[1] * ey + tool_point_m[2] * ez
    out = np.empty((4 * N_JOINTS, 3, n))
    for j, (x_a, o_a, z_c, o_c) in enumerate(frames):
        for column, axis, centre in ((j, x_a, o_a), (2 * N_JOINTS + j, z_c, o_c)):
            r = point - centre
            out[column, 0] = axis[1] * r[2] - axis[2] * r[1]
            out[column, 1] = axis[2] * r[0] - axis[0] * r[2]
            out[column, 2] = axis[0] * r[1] - axis[1] * r[0]
        out[N_JOINTS + j] = x_a
        out[3 * N_JOINTS + j] = z_c
    return out.transpose(2, 1, 0)


def _numeric(entries) -> np.ndarray:
    out = np.eye(4)
    for i, row in enumerate(entries[:3]):
        out[i] = [float(v) for v in row]
    return out


def _numeric_dh(alpha, a, theta, d) -> np.ndarray:
    return _numeric(dh_link(float(alpha), float(a), float(theta), float(d), np.cos, np.sin))


def kabsch(points_from: np.ndarray, points_to: np.ndarray) -> np.ndarray:
    """(4, 4) rigid transform T minimising |T · points_from − points_to| (both (N, 3))."""
    mean_from, mean_to = points_from.mean(axis=0), points_to.mean(axis=0)
    h = (points_from - mean_from).T @ (points_to - mean_to)
    u, _, vt = np.linalg.svd(h)
    flip = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))])
    rotation = vt.T @ flip @ u.T
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rotation, mean_to - rotation @ mean_from
    return out
