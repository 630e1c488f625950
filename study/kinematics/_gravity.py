"""Gravity torques on the joints, with a payload at the tool, and the deflection they cause.

A joint of compliance c (rad/Nm) twists by −c·τ under the torque τ that gravity puts on
it: the encoder reads q, the link after the joint sits at q_link = q − C·g(q_link, m),
C = diag(c₁..cₙ), one per joint of the model (six for a UR; a prismatic joint's in m/N). The torques g are Pinocchio's ``computeGeneralizedGravity`` on the
URDF's inertias, with a point mass m at the payload's centre of mass appended to the
last link. No dynamics are written here.

Gravity torques are linear in the inertias, so g(q, m) = g_arm(q) + m·g_unit(q), where
g_unit is the torque of a 1 kg point mass alone (a copy of the model whose links are
massless but for that point): two RNEA passes serve every payload. A test checks the
sum against a model with the m kg inertia really appended.

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> gravity = GravityModel(load_robot("ur5").model, 7)
    >>> q = np.zeros((1, 6))  # the arm stretched out horizontally
    >>> bool(abs(gravity.torques(q, np.array([5.0]))[0, 1]) > 30.0)
    True
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from study.errors import ConfigError

#: Fixed-point iterations of q_link = q − C·g(q_link), at most: each one shrinks the
#: error by about ‖C·∂g/∂q‖ (a UR: 1e-4 rad/Nm · 50 Nm/rad = 5e-3; the TIAGo's arm_3,
#: 2e-3 · 20 = 0.04), so they stop well before, once a step moves no angle by more than
#: :data:`DEFLECTION_TOL_RAD`.
DEFLECTION_ITERATIONS = 30
DEFLECTION_TOL_RAD = 1e-15
#: Below this total mass (kg) the URDF is taken to carry no inertias.
MIN_ARM_MASS_KG = 1e-6


def has_inertias(model: pin.Model) -> bool:
    """Whether the model's links carry mass (more than :data:`MIN_ARM_MASS_KG` in all)."""
    return sum(model.inertias[i].mass for i in range(model.njoints)) > MIN_ARM_MASS_KG


def payload_inertia(mass_kg: float, com_in_joint: np.ndarray) -> pin.Inertia:
    """A point mass ``mass_kg`` at ``com_in_joint`` (3,), m, in the joint's frame."""
    return pin.Inertia(float(mass_kg), np.asarray(com_in_joint, float), np.zeros((3, 3)))


class GravityModel:
    """The gravity torques g(q, m) (N, n), Nm, of an arm of n joints carrying m kg at its tool.

    Args:
        model: the arm's Pinocchio model (its inertias, its gravity vector).
        tool_frame_id: the frame the payload's centre of mass is given in (tool0).
        com_in_tool_m: (3,) the payload's centre of mass in that frame, m (default its
            origin).
        where: what to name in an error message (the URDF, the robot file).

    Raises:
        ConfigError: the URDF has no inertias (every link's mass zero).
    """

    def __init__(
        self,
        model: pin.Model,
        tool_frame_id: int,
        com_in_tool_m: np.ndarray | None = None,
        where: str = "the URDF",
    ):
        if not has_inertias(model):
            total = sum(model.inertias[i].mass for i in range(model.njoints))
            raise ConfigError(
                f"{where}: the links carry no inertias (total mass {total:g} kg); "
                "the compliance model needs the URDF's masses and centres of mass"
            )
        self.model, self.n_joints = model, int(model.nv)
        self.com_in_tool_m = (
            np.zeros(3) if com_in_tool_m is None else np.asarray(com_in_tool_m, float)
        )
        frame = model.frames[tool_frame_id]
        self.joint = int(frame.parentJoint)
        self.com_in_joint_m = frame.placement.act(self.com_in_tool_m)
        self.unit = pin.Model(model)
        for i in range(self.unit.njoints):
            self.unit.inertias[i] = pin.Inertia.Zero()
        self.unit.inertias[self.joint] = payload_inertia(1.0, self.com_in_joint_m)
        self._data = (model.createData(), self.unit.createData())

    def with_payload(self, mass_kg: float) -> pin.Model:
        """A copy of the model with ``mass_kg`` appended to the last link (for checks)."""
        out = pin.Model(self.model)
        out.appendBodyToJoint(
            self.joint, payload_inertia(mass_kg, self.com_in_joint_m), pin.SE3.Identity()
        )
        return out

    def torques(self, q: np.ndarray, payload_kg: np.ndarray) -> np.ndarray:
        """Shape (N, n): g(q, m) for link angles q (N, n), rad, and payloads m (N,), kg."""
        q = np.atleast_2d(np.asarray(q, float))
        mass = np.broadcast_to(np.asarray(payload_kg, float), (q.shape[0],))
        arm, unit = self._data
        out = np.empty((q.shape[0], self.n_joints))
        for k, qk in enumerate(q):
            out[k] = pin.computeGeneralizedGravity(self.model, arm, qk)
            if mass[k] != 0.0:
                out[k] += mass[k] * pin.computeGeneralizedGravity(self.unit, unit, qk)
        return out

    def torque_derivatives(self, q: np.ndarray, payload_kg: np.ndarray) -> np.ndarray:
        """Shape (N, n, n): ∂g/∂q at link angles q (N, n), Nm/rad (Pinocchio's derivatives)."""
        q = np.atleast_2d(np.asarray(q, float))
        mass = np.broadcast_to(np.asarray(payload_kg, float), (q.shape[0],))
        arm, unit = self._data
        out = np.empty((q.shape[0], self.n_joints, self.n_joints))
        for k, qk in enumerate(q):
            out[k] = pin.computeGeneralizedGravityDerivatives(self.model, arm, qk)
            if mass[k] != 0.0:
                out[k] += mass[k] * pin.computeGeneralizedGravityDerivatives(self.unit, unit, qk)
        return out

    def link_angles(
        self, q: np.ndarray, payload_kg: np.ndarray, compliance: np.ndarray
    ) -> np.ndarray:
        """Shape (N, n): q_link = q − C·g(q_link, m), by fixed-point iteration.

        Args:
            q: (N, n) encoder angles, rad.
            payload_kg: (N,) payloads, kg.
            compliance: (n,) joint compliances, rad/Nm (or (N, n)).
        """
        q = np.atleast_2d(np.asarray(q, float))
        compliance = np.asarray(compliance, float)
        if not np.any(compliance):
            return q.copy()
        q_link = q.copy()
        for _ in range(DEFLECTION_ITERATIONS):
            step = q - compliance * self.torques(q_link, payload_kg)
            converged = np.max(np.abs(step - q_link)) <= DEFLECTION_TOL_RAD
            q_link = step
            if converged:
                break
        return q_link

    def link_angle_derivatives(
        self, q_link: np.ndarray, payload_kg: np.ndarray, compliance: np.ndarray
    ) -> np.ndarray:
        """Shape (N, n, n): ∂q_link/∂c at the fixed point, = −(I + C·∂g/∂q)⁻¹·diag(g).

        Args:
            q_link: (N, n) link angles at the fixed point, rad.
            payload_kg: (N,) payloads, kg.
            compliance: (n,) joint compliances, rad/Nm.
        """
        g = self.torques(q_link, payload_kg)
        dg = self.torque_derivatives(q_link, payload_kg)
        lhs = np.eye(self.n_joints)[None] + np.asarray(compliance, float)[None, :, None] * dg
        rhs = -np.einsum("ij,nj->nij", np.eye(self.n_joints), g)
        return np.linalg.solve(lhs, rhs)
