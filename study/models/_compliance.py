"""A calibration model whose joints twist under gravity and payload: :class:`CompliantModel`.

The encoders read q; the links sit at q_link = q − C·g(q_link, m), C = diag(c₁..cₙ) the
joint compliances (rad/Nm; m/N for a prismatic joint), g the gravity torques of the arm carrying m kg at its tool
(:class:`study.kinematics.GravityModel`, Pinocchio on the URDF's inertias), on the nominal
geometry: a fitted placement error moves the point, not the masses, so the compliances
carry the first-order mismatch as a bias (docs/method.md: 0.5 % to 0.8 % on a TIAGo
with 1 mm / 1 mrad placement errors). The measured point is the wrapped geometric
model's at q_link. The parameters are the wrapped
model's, then ``compliance_j1_rad_per_nm`` .. ``compliance_jn_rad_per_nm`` (n = 6 on a
UR; any serial arm's joint count; ``compliance_jk_m_per_n`` for a prismatic joint).

The payload travels with the poses: this model takes q of shape (N, n + 1), the n encoder
angles (rad) and the payload (kg) of each row (:func:`with_payload`); q of shape (N, n)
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

from study.kinematics import N_JOINTS, GravityModel, Robot, model_source

from ._parameterization import Batch
from ._protocol import AtPoses, KinematicModel
from ._wrapper import Extension

#: The compliance parameters' names of a 6R arm, joint 1 to 6.
COMPLIANCE_NAMES = tuple(f"compliance_j{j + 1}_rad_per_nm" for j in range(N_JOINTS))
COMPLIANCE_UNIT = "rad/Nm"
#: Name suffix and unit of a joint's compliance by its kind.
_BY_KIND = {"revolute": ("rad_per_nm", COMPLIANCE_UNIT), "prismatic": ("m_per_n", "m/N")}
#: Prior sigma of a compliance, rad/Nm (a stiffness of 1e4 Nm/rad: a soft cobot wrist).
COMPLIANCE_PRIOR = 1e-4
#: A joint whose gravity torque spans less than this over the training rows (Nm; N for a
#: prismatic joint) is not loaded: its compliance is held at zero. Even at 1000 Nm/rad, a
#: soft geared joint, it would twist by under 1 mrad across the poses, which the fit
#: cannot tell from the joint's own geometric errors; what a compliance fitted there
#: finds is some other effect (on the TIAGo's wrist, 0.2 Nm gave 0.25 rad/Nm).
MIN_TORQUE_SPAN_NM = 1.0


def with_payload(q: np.ndarray, payload_kg: np.ndarray | float) -> np.ndarray:
    """Shape (N, n + 1): the joint angles q (N, n), rad, with each row's payload (kg) appended."""
    q = np.atleast_2d(np.asarray(q, float))
    return np.column_stack([q, np.broadcast_to(np.asarray(payload_kg, float), (q.shape[0],))])


def split_payload(q: np.ndarray, n_joints: int = N_JOINTS) -> tuple[np.ndarray, np.ndarray]:
    """The joint angles (N, n) and payloads (N,) of q (N, n + 1) or (N, n) (no payload)."""
    q = np.atleast_2d(np.asarray(q, float))
    if q.shape[1] == n_joints + 1:
        return q[:, :n_joints], q[:, n_joints]
    return q, np.zeros(q.shape[0])


def joint_kinds(robot: Robot) -> tuple[str, ...]:
    """Each joint's kind, ``revolute`` or ``prismatic`` (a UR's six are revolute)."""
    return tuple(robot.joint_kinds)


class CompliantModel(Extension):
    """A geometric model with joint compliances under gravity: see the module docstring.

    Implements :class:`study.models.KinematicModel` (positions only, no orientations).

    Args:
        base: the geometric model (a ``complete`` or ``dh`` parameterization, a subset).
        com_in_tool_m: (3,) the payload's centre of mass in the tool frame, m (default
            the tool frame's origin).
        fixed: joints (1-based) whose compliance stays zero (clipped: fitted below zero).
        unloaded: joints (1-based) whose compliance stays zero because gravity hardly
            loads them (:meth:`loaded_on`).

    Raises:
        ConfigError: the robot's URDF carries no inertias.
    """

    def __init__(
        self,
        base: KinematicModel,
        com_in_tool_m: Sequence[float] | np.ndarray | None = None,
        fixed: Sequence[int] = (),
        unloaded: Sequence[int] = (),
    ):
        self.base = base
        robot = base.robot
        self.com_in_tool_m = (
            np.zeros(3) if com_in_tool_m is None else np.asarray(com_in_tool_m, float)
        )
        self.gravity = GravityModel(
            robot.model, robot.tool_frame_id, self.com_in_tool_m, str(model_source(robot))
        )
        self.fixed = tuple(sorted({int(j) for j in fixed}))
        self.unloaded = tuple(sorted({int(j) for j in unloaded}))
        self.n_joints = n = self.gravity.n_joints
        held = set(self.fixed) | set(self.unloaded)
        self.free = np.array([j + 1 not in held for j in range(n)])
        self.n_base = base.n
        kinds = [_BY_KIND[kind] for kind in joint_kinds(robot)]
        self.names = tuple(base.names) + tuple(
            f"compliance_j{j + 1}_{suffix}" for j, (suffix, _) in enumerate(kinds)
        )
        self.units = tuple(base.units) + tuple(unit for _, unit in kinds)
        self.is_angle = np.r_[np.asarray(base.is_angle), np.zeros(n, bool)]
        self.n = self.n_base + n

    # the parameters
    def compliance(self, x: np.ndarray) -> np.ndarray:
        """Shape (n_joints,): the compliances in x (rad/Nm), zero at the fixed joints."""
        return np.where(self.free, np.asarray(x, float)[self.n_base :], 0.0)

    def inputs(self, q: np.ndarray, payload_kg: np.ndarray) -> np.ndarray:
        """Shape (N, n_joints + 1): the poses this model takes, from joint angles and payloads."""
        return with_payload(q, payload_kg)

    def link_angles(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, n_joints): the deflected link angles at poses q (N, n_joints + 1)."""
        angles, mass = split_payload(q, self.n_joints)
        return self.gravity.link_angles(angles, mass, self.compliance(x))

    # evaluation
    def positions(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 3): the measured points at poses q (N, n_joints + 1) or (N, n_joints), m."""
        return self.base.positions(self.link_angles(q, x), self.geometric(x))

    def joint_jacobians(self, q_link: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 3, n_joints): ∂P/∂q at link angles q_link, all rows at once.

        The frame Jacobian of the geometry in x
        (:meth:`study.kinematics.GravityModel.tool_jacobians`).
        """
        robot, xb = self.robot, self.geometric(x)
        rotation = (
            self.base.measurement_frame_pose(xb)[:3, :3]
            @ np.linalg.inv(robot.base_in_world)[:3, :3]
        )
        jacobian = self.gravity.tool_jacobians(self.base.pinocchio_model(xb), q_link)
        return rotation @ jacobian

    def jacobians(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 3, n): ∂P/∂x, the wrapped model's columns then the compliances'."""
        angles, mass = split_payload(q, self.n_joints)
        q_link = self.gravity.link_angles(angles, mass, self.compliance(x))
        return self._jacobians_at(q_link, mass, x)

    def _jacobians_at(self, q_link: np.ndarray, mass: np.ndarray, x: np.ndarray) -> np.ndarray:
        """:meth:`jacobians` at the deflected link angles q_link (N, n_joints) of x."""
        geometric = self.base.jacobians(q_link, self.geometric(x))
        deflection = self.gravity.link_angle_derivatives(q_link, mass, self.compliance(x))
        columns = self.joint_jacobians(q_link, x) @ deflection
        return np.concatenate([geometric, columns * self.free], axis=2)

    def at(self, q: np.ndarray) -> AtPoses:
        """This model at fixed poses q (N, n_joints + 1): ``positions(x)``, ``jacobians(x)``.

        The deflected link angles of the last compliances asked are kept: a fit asks the
        Jacobian where it has just asked the positions, and the fixed point is not solved
        twice.
        """
        angles, mass = split_payload(np.atleast_2d(np.asarray(q, float)), self.n_joints)
        last: dict[bytes, np.ndarray] = {}

        def link_angles(x: np.ndarray) -> np.ndarray:
            compliance = self.compliance(x)
            key = compliance.tobytes()
            if key not in last:
                last.clear()
                last[key] = self.gravity.link_angles(angles, mass, compliance)
            return last[key]

        return AtPoses(
            lambda x: self.base.positions(link_angles(x), self.geometric(x)),
            lambda x: self._jacobians_at(link_angles(x), mass, x),
        )

    def batch(self, q: np.ndarray) -> Batch:
        """Parameter sets (P, n) to positions (P, N, 3), for the GA: first order in C.

        P ≈ P_base(q, x_base) − (∂P/∂q)(q, 0)·C·g(q, m), the torques and the joint
        Jacobian taken once at the encoder angles and nominal geometry: enough to find
        the basin; least squares then uses the exact model.
        """
        angles, mass = split_payload(q, self.n_joints)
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
            self.base.prior_sigma(length_m, angle_rad), np.full(self.n_joints, COMPLIANCE_PRIOR)
        ]

    def own_prior_sigma(self) -> np.ndarray:
        """The compliances' MAP prior σ: none (flat, inf)."""
        return np.full(self.n_joints, np.inf)

    def with_fixed(self, joints: Sequence[int]) -> CompliantModel:
        """The same model with these joints' (1-based) compliances held at zero too."""
        return CompliantModel(
            self.base, self.com_in_tool_m, self.fixed + tuple(joints), self.unloaded
        )

    def loaded_on(self, q: np.ndarray) -> CompliantModel:
        """The same model, the joints these poses do not load held at zero.

        Args:
            q: (N, n_joints + 1) or (N, n_joints), the training poses (and payloads).

        Returns:
            A model whose ``unloaded`` joints are those whose gravity torque spans less
            than :data:`MIN_TORQUE_SPAN_NM` over the poses (joint 1 about the vertical,
            a joint with the payload on its axis, a light wrist).
        """
        angles, mass = split_payload(q, self.n_joints)
        torques = self.gravity.torques(angles, mass)
        span = np.ptp(torques, axis=0) if len(torques) else np.zeros(self.n_joints)
        unloaded = [j + 1 for j in range(self.n_joints) if span[j] < MIN_TORQUE_SPAN_NM]
        return CompliantModel(self.base, self.com_in_tool_m, self.fixed, unloaded)

    def describe(self) -> dict[str, Any]:
        """The wrapped model's description, with the compliance's."""
        out = dict(self.base.describe())
        out.update(
            n_parameters=self.n,
            base_n_parameters=self.n_base,
            compliance={
                "payload_com_in_tool_m": self.com_in_tool_m.tolist(),
                "fixed_joints": list(self.fixed),
                **({"unloaded_joints": list(self.unloaded)} if self.unloaded else {}),
            },
        )
        return out
