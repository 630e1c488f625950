"""A calibration model whose joints twist under gravity and payload: :class:`CompliantModel`.

The encoders read q; the links sit at q_link = q − C·g(q_link, m), C = diag(c₁..c₆) the
joint compliances (rad/Nm), g the gravity torques of the arm carrying m kg at its tool
(:class:`study.kinematics.GravityModel`, Pinocchio on the URDF's inertias). The measured
point is the wrapped geometric model's at q_link. The parameters are the wrapped
model's, then ``compliance_j1_rad_per_nm`` .. ``compliance_j6_rad_per_nm``.

The payload travels with the poses: this model takes q of shape (N, 7), the six encoder
angles (rad) and the payload (kg) of each row (:func:`with_payload`); q of shape (N, 6)
means no payload. Joints listed as ``fixed`` keep a compliance of zero (a zero Jacobian
column: the identifiability analysis leaves them out).

∂P/∂c = (∂P/∂q)(q_link) · ∂q_link/∂c, with ∂P/∂q from Pinocchio's frame Jacobian on the
wrapped model's Pinocchio model and ∂q_link/∂c = −(I + C·∂g/∂q)⁻¹·diag(g) (a test checks
it against finite differences).

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> from study.models import Parameterization
    >>> robot = load_robot("ur5")
    >>> model = CompliantModel(Parameterization(robot, "complete"))
    >>> model.n, model.names[-1]
    (48, 'compliance_j6_rad_per_nm')
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from study.kinematics import N_JOINTS, DHOffsets, GravityModel

from ._parameterization import Batch
from ._protocol import AtPoses, KinematicModel
from ._wrapper import Wrapper

#: The compliance parameters' names, joint 1 to 6.
COMPLIANCE_NAMES = tuple(f"compliance_j{j + 1}_rad_per_nm" for j in range(N_JOINTS))
COMPLIANCE_UNIT = "rad/Nm"
#: Prior sigma of a compliance, rad/Nm (a stiffness of 1e4 Nm/rad: a soft cobot wrist).
COMPLIANCE_PRIOR = 1e-4


def with_payload(q: np.ndarray, payload_kg: np.ndarray | float) -> np.ndarray:
    """Shape (N, 7): the joint angles q (N, 6), rad, with each row's payload (kg) appended."""
    q = np.atleast_2d(np.asarray(q, float))
    return np.column_stack([q, np.broadcast_to(np.asarray(payload_kg, float), (q.shape[0],))])


def split_payload(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The joint angles (N, 6) and payloads (N,) of q (N, 7) or (N, 6) (no payload)."""
    q = np.atleast_2d(np.asarray(q, float))
    if q.shape[1] == N_JOINTS + 1:
        return q[:, :N_JOINTS], q[:, N_JOINTS]
    return q, np.zeros(q.shape[0])


class CompliantModel(Wrapper):
    """A geometric model with joint compliances under gravity: see the module docstring.

    Implements :class:`study.models.KinematicModel` (positions only, no orientations).

    Args:
        base: the geometric model (a ``complete`` or ``dh`` parameterization, a subset).
        com_in_tool_m: (3,) the payload's centre of mass in the tool frame, m (default
            the tool frame's origin).
        fixed: joints (1-based) whose compliance stays zero.

    Raises:
        ConfigError: the robot's URDF carries no inertias.
    """

    def __init__(
        self,
        base: KinematicModel,
        com_in_tool_m: Sequence[float] | np.ndarray | None = None,
        fixed: Sequence[int] = (),
    ):
        self.base = base
        robot = base.robot
        self.com_in_tool_m = (
            np.zeros(3) if com_in_tool_m is None else np.asarray(com_in_tool_m, float)
        )
        self.gravity = GravityModel(
            robot.model, robot.tool_frame_id, self.com_in_tool_m, str(robot.spec.urdf_path)
        )
        self.fixed = tuple(sorted({int(j) for j in fixed}))
        self.free = np.array([j + 1 not in self.fixed for j in range(N_JOINTS)])
        self.n_base = base.n
        self.names = tuple(base.names) + COMPLIANCE_NAMES
        self.units = tuple(base.units) + (COMPLIANCE_UNIT,) * N_JOINTS
        self.is_angle = np.r_[np.asarray(base.is_angle), np.zeros(N_JOINTS, bool)]
        self.n = self.n_base + N_JOINTS

    # the parameters
    def compliance(self, x: np.ndarray) -> np.ndarray:
        """Shape (6,): the compliances in x (rad/Nm), zero at the fixed joints."""
        return np.where(self.free, np.asarray(x, float)[self.n_base :], 0.0)

    def geometric(self, x: np.ndarray) -> np.ndarray:
        """Shape (n_base,): the wrapped model's parameters in x."""
        return np.asarray(x, float)[: self.n_base]

    def inputs(self, q: np.ndarray, payload_kg: np.ndarray) -> np.ndarray:
        """Shape (N, 7): the poses this model takes, from joint angles and payloads."""
        return with_payload(q, payload_kg)

    def link_angles(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 6): the deflected link angles at poses q (N, 7) for parameters x."""
        angles, mass = split_payload(q)
        return self.gravity.link_angles(angles, mass, self.compliance(x))

    # evaluation
    def positions(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 3): the measured points at poses q (N, 7) (or (N, 6)), m."""
        return self.base.positions(self.link_angles(q, x), self.geometric(x))

    def joint_jacobians(self, q_link: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 3, 6): ∂P/∂q at link angles q_link (N, 6), by Pinocchio's frame Jacobian."""
        robot, xb = self.robot, self.geometric(x)
        model = self.base.pinocchio_model(xb)
        data = model.createData()
        rotation = (
            self.base.measurement_frame_pose(xb)[:3, :3]
            @ np.linalg.inv(robot.base_in_world)[:3, :3]
        )
        out = np.empty((q_link.shape[0], 3, N_JOINTS))
        for k, qk in enumerate(q_link):
            jacobian = pin.computeFrameJacobian(
                model, data, qk, robot.tool_frame_id, pin.LOCAL_WORLD_ALIGNED
            )
            out[k] = rotation @ jacobian[:3]
        return out

    def jacobians(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 3, n): ∂P/∂x, the wrapped model's columns then the compliances'."""
        angles, mass = split_payload(q)
        compliance = self.compliance(x)
        q_link = self.gravity.link_angles(angles, mass, compliance)
        geometric = self.base.jacobians(q_link, self.geometric(x))
        deflection = self.gravity.link_angle_derivatives(q_link, mass, compliance)
        columns = self.joint_jacobians(q_link, x) @ deflection
        return np.concatenate([geometric, columns * self.free], axis=2)

    def at(self, q: np.ndarray) -> AtPoses:
        """This model at fixed poses q (N, 7): ``positions(x)`` (N, 3), ``jacobians(x)``."""
        q = np.atleast_2d(np.asarray(q, float))
        return AtPoses(lambda x: self.positions(q, x), lambda x: self.jacobians(q, x))

    def batch(self, q: np.ndarray) -> Batch:
        """Parameter sets (P, n) to positions (P, N, 3), for the GA: first order in C.

        P ≈ P_base(q, x_base) − (∂P/∂q)(q, 0)·C·g(q, m), the torques and the joint
        Jacobian taken once at the encoder angles and nominal geometry: enough to find
        the basin; least squares then uses the exact model.
        """
        angles, mass = split_payload(q)
        positions_of = self.base.batch(angles)
        torque = self.gravity.torques(angles, mass)
        joint = self.joint_jacobians(angles, np.zeros(self.n))
        free = self.free.astype(float)

        def evaluate(x: np.ndarray) -> np.ndarray:
            x = np.atleast_2d(np.asarray(x, float))
            deflection = -x[:, self.n_base :] * free
            shift = np.einsum("nkj,pj,nj->pnk", joint, deflection, torque)
            return positions_of(x[:, : self.n_base]) + shift

        return evaluate

    # what the parameters mean
    def prior_sigma(self, length_m: float, angle_rad: float) -> np.ndarray:
        """Shape (n,): the wrapped model's prior sigmas, then :data:`COMPLIANCE_PRIOR`."""
        return np.r_[
            self.base.prior_sigma(length_m, angle_rad), np.full(N_JOINTS, COMPLIANCE_PRIOR)
        ]

    def links(self, x: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """The six link transforms (4, 4) and the tool in D-H frame 6 (4, 4), for x."""
        return self.base.links(self.geometric(x))

    def pinocchio_model(self, x: np.ndarray) -> pin.Model:
        """The rigid Pinocchio model of the geometry in x (the compliances are not in it)."""
        return self.base.pinocchio_model(self.geometric(x))

    def measurement_frame_pose(self, x: np.ndarray) -> np.ndarray:
        """(4, 4): the robot's base frame in the measuring device's frame, for x."""
        return self.base.measurement_frame_pose(self.geometric(x))

    def offsets(self, x: np.ndarray) -> DHOffsets | None:
        """The D-H offsets in x (``dh`` model), else None."""
        return self.base.offsets(self.geometric(x))

    def with_fixed(self, joints: Sequence[int]) -> CompliantModel:
        """The same model with these joints' (1-based) compliances held at zero too."""
        return CompliantModel(self.base, self.com_in_tool_m, self.fixed + tuple(joints))

    def describe(self) -> dict[str, Any]:
        """The wrapped model's description, with the compliance's."""
        out = dict(self.base.describe())
        out.update(
            n_parameters=self.n,
            base_n_parameters=self.n_base,
            compliance={
                "payload_com_in_tool_m": self.com_in_tool_m.tolist(),
                "fixed_joints": list(self.fixed),
            },
        )
        return out
