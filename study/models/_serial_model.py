"""Calibration models of any serial arm (:class:`~study.kinematics.SerialRobot`).

One parameter vector: a 6-D error (3 translations, 3 small rotations) on every joint
placement, in the joint's aligned frame (z along its axis) between the nominal placement
and the joint's motion, as FIGAROH's ``full_params`` applies it; the measured point (3,
with ``tool_point="unknown"``) in the last aligned frame; the measurement frame (6, with
``measurement_frame="unknown"``) as a correction of a Kabsch start. The measured point is

    base_in_measurement · E_frame · Π_i (link_i · E_i · motion_z(q_i)) · tool · p

written once with :func:`study.kinematics.chain` on NumPy arrays and CasADi symbols.
Three models are subsets of it (:func:`serial_model`):

``registration``: the frame and the marker alone (the arm at nominal);
``offsets``: plus each joint's offset along its own axis (rz for a revolute joint, dz
for a prismatic one);
``complete``: every joint error; with ``map_scale`` a Gaussian prior (MAP) holds the
joint errors near zero: σ = ``map_scale`` × (1 mm, 1 mrad).

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> model = SerialParameterization(load_robot("tiago"), "unknown", "unknown")
    >>> model.n, model.names[0], model.names[-1]
    (57, 'torso_lift_joint_dx_m', 'frame_rz_rad')
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from study.kinematics import (
    CASADI,
    MATRIX,
    NUMPY,
    Math,
    chain,
    constant,
    error_transform,
    rot_z,
    translation,
)

from ._parameterization import ERROR_AXES, FRAME_SIGMA, TOOL_POINT_SIGMA_M, Batch, kabsch
from ._placed import Placed
from ._protocol import AtPoses
from ._serial_batch import chain_at

if TYPE_CHECKING:
    import casadi as ca

#: The error along a joint's own axis: its offset (the encoder's zero), under a flat prior.
_AXIS_OFFSET = {"revolute": "rz_rad", "prismatic": "dz_m"}
#: The prior σ of a joint error at ``map_scale`` = 1: 1 mm and 1 mrad.
MAP_UNIT = (1e-3, 1e-3)


class SerialParameterization(Placed):
    """Joint-placement errors, marker and frame of a serial arm: P(q, x).

    Implements :class:`study.models.KinematicModel`. ``kind`` is ``"serial"``.

    Args:
        robot: a :class:`study.kinematics.SerialRobot`.
        measurement_frame: ``"known"`` or ``"unknown"`` (6 frame parameters).
        tool_point: ``"known"`` or ``"unknown"`` (3 marker parameters).
        base_in_measurement: (4, 4) the base frame in the device's frame at x = 0.
        map_scale: None (no prior), or the scale of the Gaussian prior on joint errors.
    """

    kind = "serial"

    def __init__(
        self,
        robot: Any,
        measurement_frame: str = "known",
        tool_point: str = "known",
        base_in_measurement: np.ndarray | None = None,
        map_scale: float | None = None,
    ):
        self.robot = robot
        self.measurement_frame, self.tool_point = measurement_frame, tool_point
        self.base_in_measurement = (
            np.eye(4) if base_in_measurement is None else np.asarray(base_in_measurement, float)
        )
        self.tool_in_flange = robot.tool_in_flange
        self.map_scale = map_scale
        names = [f"{joint}_{axis}" for joint in robot.joint_names for axis in ERROR_AXES]
        if tool_point == "unknown":
            names += ["tool_x_m", "tool_y_m", "tool_z_m"]
        if measurement_frame == "unknown":
            names += [f"frame_{axis}" for axis in ERROR_AXES]
        self.names = tuple(names)
        self.units = tuple(name.rsplit("_", 1)[1] for name in names)
        self.is_angle = np.array([u == "rad" for u in self.units])
        self.n = len(names)
        self._functions: tuple[ca.Function, ca.Function] | None = None

    # --- the model, on entries --------------------------------------------------------
    def pose_entries(self, x: Any, q: Any, cq: Any, sq: Any, math: Math) -> list[list[Any]]:
        """The measured pose (3 x 4 nested list) for parameters x and joint values q."""
        start = constant(self.base_in_measurement)[:3]
        links: list[list[Any]] = []
        if self.measurement_frame == "unknown":
            links.append([error_transform([x[self.n - 6 + i] for i in range(6)], math)])
        for j, (link, kind) in enumerate(
            zip(self.robot.nominal_links, self.robot.joint_kinds, strict=True)
        ):
            motion = rot_z(cq[j], sq[j]) if kind == "revolute" else translation(0.0, 0.0, q[j])
            error = error_transform([x[6 * j + i] for i in range(6)], math)
            links.append([constant(link), error, motion])
        end = [constant(self.tool_in_flange)]
        if self.tool_point == "unknown":
            k = 6 * self.robot.n_joints
            end.append(translation(x[k], x[k + 1], x[k + 2]))
        return chain(links, math, start, end)

    def symbolic(self) -> tuple[ca.Function, ca.Function]:
        """CasADi's ``measured_point(q, x)`` (3,) and its Jacobian (3, n), built once."""
        if self._functions is None:
            import casadi as ca  # on use (its import is not every command's)

            n_q = self.robot.n_joints
            q, x = ca.SX.sym("q", n_q), ca.SX.sym("x", self.n)
            cq = [ca.cos(q[j]) for j in range(n_q)]
            sq = [ca.sin(q[j]) for j in range(n_q)]
            pose = self.pose_entries(x, [q[j] for j in range(n_q)], cq, sq, CASADI)
            point = ca.vertcat(*[pose[i][3] for i in range(3)])
            self._functions = (
                ca.Function("measured_point", [q, x], [point]),
                ca.Function("measured_point_jacobian", [q, x], [ca.jacobian(point, x)]),
            )
        return self._functions

    # --- evaluation -------------------------------------------------------------------
    def positions(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 3): the measured points predicted for q (N, n_joints) and x (n,), m."""
        return self.at(q).positions(x)

    def jacobians(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 3, n): ∂P/∂x, by the chain rule over the rows (:func:`chain_at`)."""
        return self.at(q).jacobians(x)

    def at(self, q: np.ndarray) -> AtPoses:
        """The model at fixed poses q (N, n_joints): NumPy over the rows (:func:`chain_at`)."""
        return chain_at(self, q)

    def batch(self, q: np.ndarray) -> Batch:
        """A function mapping parameter sets (P, n) to positions (P, N, 3), for the GA."""
        q = np.atleast_2d(q)
        qs = [q[None, :, j] for j in range(q.shape[1])]
        cq, sq = [np.cos(v) for v in qs], [np.sin(v) for v in qs]

        def evaluate(x: np.ndarray) -> np.ndarray:
            x = np.atleast_2d(x)
            pose = self.pose_entries([x[:, i, None] for i in range(self.n)], qs, cq, sq, NUMPY)
            out = np.empty((x.shape[0], q.shape[0], 3))
            for k in range(3):
                out[..., k] = pose[k][3]
            return out

        return evaluate

    # --- what the parameters mean -----------------------------------------------------
    def prior_sigma(self, length_m: float, angle_rad: float) -> np.ndarray:
        """Shape (n,): the search scale of each parameter, in its own unit."""
        sigma = np.where(self.is_angle, angle_rad, length_m)
        for i, name in enumerate(self.names):
            if name.startswith("tool_"):
                sigma[i] = TOOL_POINT_SIGMA_M
            if name.startswith("frame_"):
                sigma[i] = FRAME_SIGMA[1] if self.is_angle[i] else FRAME_SIGMA[0]
        return sigma

    def map_sigma(self) -> np.ndarray | None:
        """Shape (n,): the MAP prior σ (inf: flat, for the marker and frame), or None."""
        if self.map_scale is None:
            return None
        sigma = np.where(self.is_angle, MAP_UNIT[1], MAP_UNIT[0]) * self.map_scale
        offsets = {
            f"{j}_{_AXIS_OFFSET[k]}"
            for j, k in zip(self.robot.joint_names, self.robot.joint_kinds, strict=True)
        }
        flat = [name.startswith(("tool_", "frame_")) or name in offsets for name in self.names]
        return np.where(flat, np.inf, sigma)

    def links(self, x: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """The n links (4, 4) with their errors, and the measured point's frame (4, 4)."""
        x = np.asarray(x, float)
        links = [
            link @ error_transform(x[6 * j : 6 * j + 6], MATRIX)
            for j, link in enumerate(self.robot.nominal_links)
        ]
        tool = self.tool_in_flange.copy()
        if self.tool_point == "unknown":
            k = 6 * self.robot.n_joints
            tool = tool @ MATRIX.matrix(translation(*x[k : k + 3]))
        return links, tool

    def offsets(self, x: np.ndarray) -> None:
        """None: a serial arm's model has no D-H offsets."""
        return None

    def describe(self) -> dict[str, Any]:
        """What the model is, as ``parameters.json`` stores it."""
        out: dict[str, Any] = {
            "kind": self.kind,
            "measurement_frame": self.measurement_frame,
            "tool_point": self.tool_point,
            "n_parameters": self.n,
        }
        if self.map_scale is not None:
            out["map_scale"] = self.map_scale
        return out


def build_serial_model(
    robot: Any,
    measurements: Any,
    measurement_frame: str = "unknown",
    tool_point: str = "unknown",
    map_scale: float | None = None,
) -> SerialParameterization:
    """The full serial model for these measurements; an unknown frame starts from Kabsch."""
    start = None
    if measurement_frame == "unknown":
        start = kabsch(robot.tool_position(measurements.q), measurements.positions_m)
    return SerialParameterization(robot, measurement_frame, tool_point, start, map_scale)
