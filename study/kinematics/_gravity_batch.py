"""Gravity torques of an arm of 1-DoF joints, for all rows at once, in NumPy.

:class:`BatchGravity` serves :class:`~study.kinematics.GravityModel` where every joint
is a revolute or prismatic joint about a fixed axis: the torques by RNEA's two passes on
vectors, their derivatives and the tool's frame Jacobian from the joints' world frames.
Pinocchio's row-by-row functions give the same to rounding (``tests/models/test_serial_batch.py``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def joint_axes(model: pin.Model) -> list[tuple[np.ndarray, bool]] | None:
    """Each joint's unit axis in its own frame and whether it is revolute; None if one is neither."""
    out = []
    for i in range(1, model.njoints):
        joint = model.joints[i]
        if joint.nq != 1 or joint.nv != 1:
            return None
        data = joint.createData()
        joint.calc(data, np.zeros(1))
        motion = np.asarray(data.S).reshape(6)  # (linear, angular) for a unit velocity
        linear, angular = motion[:3], motion[3:]
        if np.linalg.norm(linear) < 1e-12 and abs(np.linalg.norm(angular) - 1.0) < 1e-12:
            out.append((angular.copy(), True))
        elif np.linalg.norm(angular) < 1e-12 and abs(np.linalg.norm(linear) - 1.0) < 1e-12:
            out.append((linear.copy(), False))
        else:
            return None
    return out


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (..., 3) arrays (broadcast)."""
    a, b = np.broadcast_arrays(a, b)
    out = np.empty(a.shape)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _turn(axis: np.ndarray, c: np.ndarray, s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(N, 3): the rows v turned about the unit axis by the angles of cosine c and sine s (N, 1)."""
    return v * c + cross(axis, v) * s + np.outer(v @ axis, axis) * (1.0 - c)


class BatchGravity:
    """Gravity torques and their derivatives of an arm of 1-DoF joints, for N rows at once.

    Args:
        model: the Pinocchio model (joints revolute or prismatic about fixed axes).
        axes: :func:`joint_axes` of the model.
    """

    def __init__(self, model: pin.Model, axes: list[tuple[np.ndarray, bool]]):
        self.parents = [int(model.parents[i]) - 1 for i in range(1, model.njoints)]
        self.axes = [axis for axis, _ in axes]
        self.revolute = [revolute for _, revolute in axes]
        self.placements = [model.jointPlacements[i].homogeneous for i in range(1, model.njoints)]
        self.force = -np.asarray(model.gravity.linear, float)  # f = −g: what holds a mass up
        n = len(axes)
        below = np.eye(n, dtype=bool)  # below[i, k]: k is i or in i's subtree
        for k in range(n - 1, -1, -1):
            if self.parents[k] >= 0:
                below[self.parents[k]] |= below[k]
        self.below = below

    def frames(self, q: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
        """Per joint: its body's rotation (N, 3, 3) and origin (N, 3), and its world axis (N, 3).

        Every product has a constant right factor, so each is one matrix product of the
        stacked rows ((N·3, 3) · (3, 3)): a rotation by q about the unit axis k is
        I + sin q · K + (1 − cos q) · K², K the cross-product matrix of k.
        """
        rotations: list[np.ndarray] = []
        origins: list[np.ndarray] = []
        axes: list[np.ndarray] = []
        rows = q.shape[0]
        for i, (axis, placement) in enumerate(zip(self.axes, self.placements, strict=True)):
            parent = self.parents[i]
            if parent < 0:
                rotation = np.broadcast_to(placement[:3, :3], (rows, 3, 3))
                origin = np.broadcast_to(placement[:3, 3], (rows, 3))
            else:
                stacked = rotations[parent].reshape(-1, 3)
                rotation = (stacked @ placement[:3, :3]).reshape(rows, 3, 3)
                origin = origins[parent] + (stacked @ placement[:3, 3]).reshape(rows, 3)
            world_axis = (rotation.reshape(-1, 3) @ axis).reshape(rows, 3)
            if self.revolute[i]:
                skew = cross(np.broadcast_to(axis, (3, 3)), np.eye(3)).T  # skew @ v = axis × v
                stacked = rotation.reshape(-1, 3)
                once = (stacked @ skew).reshape(rows, 3, 3)
                twice = (stacked @ (skew @ skew)).reshape(rows, 3, 3)
                c, s = np.cos(q[:, i])[:, None, None], np.sin(q[:, i])[:, None, None]
                rotation = rotation + s * once + (1.0 - c) * twice
            else:
                origin = origin + world_axis * q[:, i, None]
            rotations.append(np.ascontiguousarray(rotation))
            origins.append(np.ascontiguousarray(origin))
            axes.append(world_axis)
        return rotations, origins, axes

    def moments(
        self, frames: tuple, masses: np.ndarray, levers: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Subtree masses (n,) and first moments about each joint's origin (N, n, 3).

        Args:
            frames: :meth:`frames` at the rows.
            masses: (n,) each joint's body mass, kg.
            levers: (n, 3) each body's centre of mass in its joint's frame, m.
        """
        rotations, origins, _ = frames
        rows = origins[0].shape[0]
        centres = np.stack(
            [
                o + (r.reshape(-1, 3) @ lever).reshape(rows, 3)
                for r, o, lever in zip(rotations, origins, levers, strict=True)
            ],
            axis=1,
        )
        weights = self.below * masses[None, :]  # (n, n): row i sums i's subtree
        total = weights.sum(axis=1)
        first = np.tensordot(centres, weights, axes=([1], [1])).transpose(0, 2, 1)  # (N, n, 3)
        return total, first - total[None, :, None] * np.stack(origins, axis=1)

    def torques(self, q: np.ndarray, masses: np.ndarray, levers: np.ndarray) -> np.ndarray:
        """(N, n): the torques (forces on a prismatic joint) that hold the bodies up.

        RNEA's two passes on vectors, in each joint's own frame: f (the force that holds
        1 kg up) carried out to every joint, then each subtree's mass and first moment
        about its joint carried back to the parent; τ_i = k_i · (S_i × f_i) on a revolute
        joint of axis k_i, M_i k_i · f_i on a prismatic one.
        """
        n, rows = len(self.axes), q.shape[0]
        trig = [(np.cos(q[:, i, None]), np.sin(q[:, i, None])) for i in range(n)]
        forces: list[np.ndarray] = []
        for i, (axis, placement) in enumerate(zip(self.axes, self.placements, strict=True)):
            outer = self.force[None] if self.parents[i] < 0 else forces[self.parents[i]]
            f = outer @ placement[:3, :3]  # Rᵀ f, row-wise
            if self.revolute[i]:
                f = _turn(axis, trig[i][0], -trig[i][1], f)
            forces.append(np.broadcast_to(f, (rows, 3)))
        moments = [np.broadcast_to(masses[i] * levers[i], (rows, 3)).copy() for i in range(n)]
        totals = (self.below * masses[None, :]).sum(axis=1)
        out = np.empty((rows, n))
        for i in range(n - 1, -1, -1):
            axis = self.axes[i]
            if self.revolute[i]:
                out[:, i] = cross(moments[i], forces[i]) @ axis
            else:
                out[:, i] = totals[i] * (forces[i] @ axis)
            parent = self.parents[i]
            if parent >= 0:
                placement = self.placements[i]
                if self.revolute[i]:
                    carried = _turn(axis, trig[i][0], trig[i][1], moments[i])
                else:
                    carried = moments[i] + totals[i] * q[:, i, None] * axis
                moments[parent] += totals[i] * placement[:3, 3] + carried @ placement[:3, :3].T
        return out

    def derivatives(self, frames: tuple, masses: np.ndarray, levers: np.ndarray) -> np.ndarray:
        """(N, n, n): ∂τ_j/∂q_i at [:, j, i], as Pinocchio's gravity derivatives.

        A revolute joint i turns its subtree about its axis z_i. On a revolute joint j it
        below i (or i itself) it turns z_j and S_j: z_i · ((z_j × S_j) × f); above i, it
        moves part of j's load: z_j · ((z_i × S_i) × f). On a prismatic joint j below i,
        it turns the axis: M_j z_i · (z_j × f). A prismatic joint i shifts its subtree
        along z_i: nothing on the joints below it, M_i z_j · (z_i × f) on a revolute j above.
        """
        total, moment = self.moments(frames, masses, levers)
        z = np.stack(frames[2], axis=1)  # (N, n, 3)
        u = cross(cross(z, moment), self.force)  # (z_b × S_b) × f
        y = cross(z, self.force)  # z_b × f
        g = np.sum(z[:, :, None, :] * u[:, None, :, :], axis=-1)  # [n, a, b] = z_a · u_b
        h = np.sum(z[:, :, None, :] * y[:, None, :, :], axis=-1)  # z_a · y_b
        rev = np.array(self.revolute)
        below, other = self.below, self.below.T & ~np.eye(rev.size, dtype=bool)
        turning = below & rev[:, None]  # [i, j]: revolute i turns j (j in i's subtree)
        x = np.where(turning & rev[None, :], g, 0.0)
        x += np.where(turning & ~rev[None, :], total[None, None, :] * h, 0.0)
        x += np.where(other & rev[None, :] & rev[:, None], g.transpose(0, 2, 1), 0.0)
        x += np.where(
            other & rev[None, :] & ~rev[:, None], total[None, :, None] * h.transpose(0, 2, 1), 0.0
        )
        return x.transpose(0, 2, 1)
