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

Both passes run over all the rows at once in NumPy (:class:`~study.kinematics._gravity_batch.BatchGravity`) where every
joint is a revolute or prismatic joint about a fixed axis (every arm the package
loads): with f = −gravity, a subtree's mass M_i and first moment S_i = Σ m_k (c_k − o_i)
about joint i's origin o_i, the torque is z_i · (S_i × f) on a revolute joint and
M_i z_i · f on a prismatic one (Pinocchio's RNEA gives the same to rounding; a test
checks it and the derivatives to 1e-10). Another joint kind falls back to Pinocchio,
row by row.

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> gravity = GravityModel(load_robot("ur5").model, 7)
    >>> q = np.zeros((1, 6))  # the arm stretched out horizontally
    >>> bool(abs(gravity.torques(q, np.array([5.0]))[0, 1]) > 30.0)
    True
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from study.errors import ConfigError

from ._gravity_batch import BatchGravity, cross, joint_axes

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
        self.tool_frame_id = tool_frame_id
        self.joint = int(frame.parentJoint)
        self.com_in_joint_m = frame.placement.act(self.com_in_tool_m)
        self.unit = pin.Model(model)
        for i in range(self.unit.njoints):
            self.unit.inertias[i] = pin.Inertia.Zero()
        self.unit.inertias[self.joint] = payload_inertia(1.0, self.com_in_joint_m)
        self._data = (model.createData(), self.unit.createData())
        axes = joint_axes(model)
        self._batch = None if axes is None else BatchGravity(model, axes)
        arm = [model.inertias[i] for i in range(1, model.njoints)]
        unit_mass = np.zeros(self.n_joints)
        unit_lever = np.zeros((self.n_joints, 3))
        unit_mass[self.joint - 1], unit_lever[self.joint - 1] = 1.0, self.com_in_joint_m
        #: (masses (n,), levers (n, 3)) of the arm and of the 1 kg point payload.
        self._bodies = (
            (np.array([i.mass for i in arm]), np.array([i.lever for i in arm]).reshape(-1, 3)),
            (unit_mass, unit_lever),
        )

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
        if self._batch is not None:
            return self._batched(self._batch.torques, q, mass)
        arm, unit = self._data
        out = np.empty((q.shape[0], self.n_joints))
        for k, qk in enumerate(q):
            out[k] = pin.computeGeneralizedGravity(self.model, arm, qk)
            if mass[k] != 0.0:
                out[k] += mass[k] * pin.computeGeneralizedGravity(self.unit, unit, qk)
        return out

    def tool_jacobians(self, model: pin.Model, q: np.ndarray) -> np.ndarray:
        """Shape (N, 3, n): ∂(tool frame origin)/∂q of ``model`` in its world frame, all rows.

        Pinocchio's ``computeFrameJacobian`` in ``LOCAL_WORLD_ALIGNED``, its linear rows.

        Args:
            model: this arm's model with other joint and frame placements (a calibrated
                geometry: the same joints, the same frame ids).
            q: (N, n) joint values, rad (m for a prismatic joint).
        """
        q = np.atleast_2d(np.asarray(q, float))
        axes = joint_axes(model) if self._batch is not None else None
        if axes is None:
            data = model.createData()
            return np.array(
                [
                    pin.computeFrameJacobian(
                        model, data, qk, self.tool_frame_id, pin.LOCAL_WORLD_ALIGNED
                    )[:3]
                    for qk in q
                ]
            ).reshape(q.shape[0], 3, self.n_joints)
        batch = BatchGravity(model, axes)
        rotations, origins, world_axes = batch.frames(q)
        frame = model.frames[self.tool_frame_id]
        last = int(frame.parentJoint) - 1
        point = origins[last] + (
            rotations[last].reshape(-1, 3) @ frame.placement.translation
        ).reshape(-1, 3)
        out = np.zeros((q.shape[0], 3, self.n_joints))
        for j in range(self.n_joints):
            if batch.below[j, last]:
                revolute = cross(world_axes[j], point - origins[j])
                out[:, :, j] = revolute if batch.revolute[j] else world_axes[j]
        return out

    def _batched(self, of: Any, q: np.ndarray, mass: np.ndarray) -> np.ndarray:
        """``of(frames, masses, levers)`` of the arm, plus each row's payload times the unit's."""
        assert self._batch is not None
        frames = q if of == self._batch.torques else self._batch.frames(q)
        out = of(frames, *self._bodies[0])
        loaded = mass != 0.0
        if np.any(loaded):
            unit = of(frames, *self._bodies[1])
            shape = (-1,) + (1,) * (unit.ndim - 1)
            out[loaded] += mass[loaded].reshape(shape) * unit[loaded]
        return out

    def torque_derivatives(self, q: np.ndarray, payload_kg: np.ndarray) -> np.ndarray:
        """Shape (N, n, n): ∂g/∂q at link angles q (N, n), Nm/rad (Pinocchio's derivatives)."""
        q = np.atleast_2d(np.asarray(q, float))
        mass = np.broadcast_to(np.asarray(payload_kg, float), (q.shape[0],))
        if self._batch is not None:
            return self._batched(self._batch.derivatives, q, mass)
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
