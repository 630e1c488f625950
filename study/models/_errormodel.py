"""The CasADi symbolic model P(q, p) and its first-order error model ΔP = N·Δp.

``p`` is the 24-vector of D-H offsets (order of :func:`study.kinematics.parameter_names`). The
functions are built once per robot and evaluated batched with ``casadi.Function.map``.
They are checked against Pinocchio in the tests, and :func:`first_order_check` reports,
for a given offset vector, how far the linear model ``N·Δp`` is from the true
displacement of the perturbed Pinocchio model.

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> from study.models import SymbolicModel
    >>> model = SymbolicModel.for_robot(load_robot("ur5"))
    >>> q = np.zeros((1, 6))
    >>> model.positions(q, np.zeros(24)).round(5)
    array([[-0.81725, -0.19145, -0.00549]])
    >>> model.jacobians(q, np.zeros(24)).shape
    (1, 3, 24)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from study.errors import ConfigError
from study.kinematics import DHOffsets, Robot

from ._dh_parameterization import Parameterization
from ._protocol import KinematicModel

if TYPE_CHECKING:
    import casadi as ca

_MODELS: dict[bytes, SymbolicModel] = {}


@dataclass
class SymbolicModel:
    """CasADi functions of one robot's D-H chain, built once: ``Parameterization(robot, "dh")``'s.

    Attributes:
        position: ``tool_position(q[6], p[24]) -> [3]``, m, base frame.
        rotation: ``tool_rotation(q, p) -> [9]``, the tool rotation matrix, column-major.
        position_jacobian: ``N(q, p) -> [3x24]``, ∂P/∂p (m/rad or m/m).
    """

    position: ca.Function
    rotation: ca.Function
    position_jacobian: ca.Function

    @classmethod
    def for_robot(cls, robot: Robot) -> SymbolicModel:
        """The functions of ``robot`` (cached per D-H table and tool)."""
        import casadi as ca  # on use: 0.015 s of every command's start otherwise

        if robot.dh is None:
            raise ConfigError(f"{robot.spec.source}: robot {robot.name!r} has no six-row D-H table")
        key = robot.dh.to_vector().tobytes() + robot.tool_in_flange.tobytes()
        if key not in _MODELS:
            q, p, pose = Parameterization(robot, "dh").symbolic_pose()
            position = ca.vertcat(*[pose[i][3] for i in range(3)])
            rotation = ca.vertcat(*[pose[i][j] for j in range(3) for i in range(3)])
            _MODELS[key] = cls(
                ca.Function("tool_position", [q, p], [position], ["q", "p"], ["position"]),
                ca.Function("tool_rotation", [q, p], [rotation], ["q", "p"], ["rotation"]),
                ca.Function("N", [q, p], [ca.jacobian(position, p)], ["q", "p"], ["N"]),
            )
        return _MODELS[key]

    def positions(self, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Shape (N, 3): tool positions for q of shape (N, 6) and one offset vector p (24,), m."""
        q = np.atleast_2d(q)
        out = self.position.map(q.shape[0])(q.T, np.asarray(p, dtype=float))
        return np.array(out).T

    def rotations(self, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Shape (N, 3, 3): tool rotations in the base frame."""
        q = np.atleast_2d(q)
        out = np.array(self.rotation.map(q.shape[0])(q.T, np.asarray(p, dtype=float)))
        return out.T.reshape(-1, 3, 3).transpose(0, 2, 1)

    def jacobians(self, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Shape (N, 3, 24): N = ∂P/∂p at each configuration."""
        q = np.atleast_2d(q)
        out = np.array(self.position_jacobian.map(q.shape[0])(q.T, np.asarray(p, dtype=float)))
        return out.reshape(3, q.shape[0], -1).transpose(1, 0, 2)


def measured_points_by_pinocchio(model: KinematicModel, x: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Shape (N, 3): the points a parameterization predicts, computed by Pinocchio (not CasADi)."""
    robot = model.robot
    points = robot.tool_position(q, model=model.pinocchio_model(x))
    frame = model.measurement_frame_pose(x)
    return points @ frame[:3, :3].T + frame[:3, 3]


def linearisation_check(model: KinematicModel, x: np.ndarray, q: np.ndarray) -> dict[str, Any]:
    """Check ΔP ≈ N·Δx for a parameterization, against Pinocchio, at Δx and Δx / 2.

    Args:
        model: a :class:`study.models.Parameterization`.
        x: shape (n,), the parameter change Δx (e.g. the identified one).
        q: shape (N, 6), the poses used, rad.

    Returns:
        A dict: ``max_displacement_mm`` (largest |ΔP|), ``max_remainder_mm`` (largest
        |ΔP − N·Δx|), the same at half of Δx, and ``remainder_ratio`` (≈ 4 when the
        remainder is quadratic, as it is for a correct first-order model).
    """
    q = np.atleast_2d(q)
    zero = np.zeros(model.n)
    start = measured_points_by_pinocchio(model, zero, q)
    jacobians = model.jacobians(q, zero)
    out: dict[str, Any] = {"poses": int(q.shape[0])}
    remainders = []
    for scale, label in ((1.0, ""), (0.5, "_half")):
        dx = np.asarray(x, dtype=float) * scale
        true_dp = measured_points_by_pinocchio(model, dx, q) - start
        remainder = float(np.max(np.linalg.norm(true_dp - jacobians @ dx, axis=1)))
        remainders.append(remainder)
        out[f"max_displacement_mm{label}"] = float(np.max(np.linalg.norm(true_dp, axis=1))) * 1e3
        out[f"max_remainder_mm{label}"] = remainder * 1e3
    out["remainder_ratio"] = remainders[0] / remainders[1] if remainders[1] > 0 else float("nan")
    return out


def first_order_check(robot: Robot, offsets: DHOffsets, q: np.ndarray) -> dict[str, Any]:
    """Check the paper's ΔP = N·Δp (eq. 4-5) for D-H offsets: see :func:`linearisation_check`.

    Example:
        >>> import numpy as np
        >>> from study import load_robot, DHOffsets
        >>> robot = load_robot("ur5")
        >>> q = robot.sample_configurations(20, np.random.default_rng(0))
        >>> offsets = DHOffsets.from_vector(np.full(24, 1e-4))
        >>> check = first_order_check(robot, offsets, q)
        >>> 3.9 < check["remainder_ratio"] < 4.1
        True
    """
    return linearisation_check(Parameterization(robot, "dh"), offsets.to_vector(), q)
