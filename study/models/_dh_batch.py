"""The D-H member at fixed poses, batched over the rows: ∂P/∂x and ∂P/∂q in NumPy.

The measured point of :class:`~study.models.Parameterization` is

    P = B · E_f · Π_j (K_j · Rz(q_j)) · tool · (t, 1),

B the base in the measuring device's frame, E_f the frame's 6-D error (unknown frame),
K_j link j: ``dh``, the modified D-H link Rx(α'_j) · Dx(a'_j) · Rz(θ'_j) · Dz(d'_j) of the
table plus its offsets; ``complete``, the nominal link L_j then the joint's 6-D error
E_j = Trans(d) · Rz(c) · Ry(b) · Rx(a); t the marker (``dh`` with an unknown tool point),
the tool error's translation (``complete``: its rotation does not move the point), or 0.
One forward pass with (N, 4, 4) stacks gives every frame, and each column is geometric:

- ``dh``: with A_j the frame before link j and C_j = A_j · Rx(α') · Dx(a'),
  ∂P/∂α_j = x(A_j) × (P − o(A_j)), ∂P/∂a_j = x(A_j), ∂P/∂θ_j = z(C_j) × (P − o(C_j)),
  ∂P/∂d_j = z(C_j);
- ``complete``: with A_j = (frame before link j) · L_j and v_j the point in the frame
  A_j · E_j, ∂P/∂(translation) = R(A_j), ∂P/∂(angle k) = R(A_j) · ∂R(E_j)/∂k · v_j
  (:func:`~study.models._chain_batch.error_rotation_derivatives`);
- the marker's (or tool translation's) ∂P/∂t = R(frame 6) · R(tool); the frame's error
  as a complete joint's, at B;
- ∂P/∂q_j = z(J_j) × (P − o(J_j)), J_j the frame after Rz(q_j).

The positions stay the NumPy chain's (:meth:`~study.models.BaseParameterization.batch`);
these replace the CasADi graph's Jacobian (kept: the reference a test checks them against
to 1e-12) at some twelve times less cost (the UR10's 2773 rows).

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> from study.models import Parameterization
    >>> model = Parameterization(load_robot("ur5"), "complete", None, "unknown", "unknown")
    >>> q, x = np.full((2, 6), 0.3), np.full(model.n, 1e-3)
    >>> fast = DHChainAt(model, q).jacobians(x)
    >>> bool(np.allclose(fast, model.casadi_at(q).jacobians(x), rtol=0, atol=1e-12))
    True
"""

from __future__ import annotations

from typing import Any

import numpy as np

from study.kinematics import N_JOINTS, link_transform

from ._chain_batch import _motions, error_matrix, error_rotation_derivatives


def _dh_link(alpha: float, a: float, theta: float, d: float) -> tuple[np.ndarray, np.ndarray]:
    """(4, 4) Rx(α) · Dx(a), and the whole link Rx(α) · Dx(a) · Rz(θ) · Dz(d)."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    partial = np.array([[1.0, 0, 0, a], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1.0]])
    return partial, link_transform(float(alpha), float(a), float(theta), float(d))


class DHChainAt:
    """A :class:`~study.models.Parameterization` at fixed poses q (N, 6): see the module docstring.

    Args:
        model: the parameterization (``dh`` or ``complete``, any frame and tool point).
        q: (N, 6) joint angles, rad.
    """

    def __init__(self, model: Any, q: np.ndarray):
        self.model = model
        self.n = model.n
        self.rows = np.atleast_2d(q).shape[0]
        self.motions = _motions(("revolute",) * N_JOINTS, np.atleast_2d(np.asarray(q, float)))
        self.table = model.table.to_vector()
        self.nominal = model.table_links
        self.frame = model.measurement_frame == "unknown"
        # where t (the point's 3 coordinates in the tool frame) sits in x, or None (t = 0)
        self.point_index = 36 if model.kind == "complete" else model.marker_index

    def _start(self, x: np.ndarray) -> np.ndarray:
        base = np.asarray(self.model.base_in_measurement, float)
        return base @ error_matrix(x[self.n - 6 :]) if self.frame else base

    def _point(self, x: np.ndarray) -> np.ndarray:
        k, tool = self.point_index, np.asarray(self.model.tool_in_flange, float)
        return tool[:, 3].copy() if k is None else tool @ np.r_[x[k : k + 3], 1.0]

    def _forward(self, x: np.ndarray) -> tuple[list[Any], np.ndarray, np.ndarray]:
        """Per joint (its link's frames, the frame after Rz(q_j)), frame 6 (N, 4, 4), P (N, 3)."""
        frame = np.broadcast_to(self._start(x), (self.rows, 4, 4))
        joints = []
        for j in range(N_JOINTS):
            if self.model.kind == "dh":
                primed = [self.table[i * N_JOINTS + j] + x[i * N_JOINTS + j] for i in range(4)]
                partial, link = _dh_link(*primed)
                frames = (frame, frame @ partial)  # A_j, C_j
            else:
                placed = frame @ self.nominal[j]
                link = self.nominal[j] @ error_matrix(x[6 * j : 6 * j + 6])
                frames = (placed, frame @ link)  # A_j, A_j · E_j
            frame = (frame @ link) @ self.motions[j]
            joints.append((frames, frame))
        point = frame[:, :3, :] @ self._point(x)
        return joints, frame, point

    def jacobians(self, x: np.ndarray) -> np.ndarray:
        """(N, 3, n): ∂P/∂x."""
        return self.jacobians_with_joints(x)[0]

    def jacobians_with_joints(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(∂P/∂x (N, 3, n), ∂P/∂q (N, 3, 6))``."""
        x = np.asarray(x, float)
        joints, last, point = self._forward(x)
        out = np.zeros((self.rows, 3, self.n))
        joint = np.empty((self.rows, 3, N_JOINTS))
        for j, ((first, second), after) in enumerate(joints):
            if self.model.kind == "dh":
                self._dh_columns(out, j, first, second, point)
            else:
                self._error_columns(out, 6 * j, first, second, x[6 * j : 6 * j + 6], point)
            joint[:, :, j] = np.cross(after[:, :3, 2], point - after[:, :3, 3])
        k = self.point_index
        if k is not None:
            tool = np.asarray(self.model.tool_in_flange, float)
            out[:, :, k : k + 3] = last[:, :3, :3] @ tool[:3, :3]
        if self.frame:
            base = np.asarray(self.model.base_in_measurement, float)
            start = self._start(x)
            placed = np.broadcast_to(base, (self.rows, 4, 4))
            moved = np.broadcast_to(start, (self.rows, 4, 4))
            self._error_columns(out, self.n - 6, placed, moved, x[self.n - 6 :], point)
        return out, joint

    @staticmethod
    def _dh_columns(
        out: np.ndarray, j: int, a: np.ndarray, c: np.ndarray, point: np.ndarray
    ) -> None:
        """Joint j's four D-H columns (α, a, θ, d) into ``out``."""
        out[:, :, j] = np.cross(a[:, :3, 0], point - a[:, :3, 3])
        out[:, :, N_JOINTS + j] = a[:, :3, 0]
        out[:, :, 2 * N_JOINTS + j] = np.cross(c[:, :3, 2], point - c[:, :3, 3])
        out[:, :, 3 * N_JOINTS + j] = c[:, :3, 2]

    @staticmethod
    def _error_columns(
        out: np.ndarray,
        start: int,
        placed: np.ndarray,
        moved: np.ndarray,
        error: np.ndarray,
        point: np.ndarray,
    ) -> None:
        """A 6-D error's columns: P = placed · E · v, moved = placed · E (both (N, 4, 4))."""
        rotation = placed[:, :3, :3]
        out[:, :, start : start + 3] = rotation
        v = np.einsum("nba,nb->na", moved[:, :3, :3], point - moved[:, :3, 3])  # Rᵀ(P − o)
        derivatives = error_rotation_derivatives(error)  # (3 angles, 3, 3)
        turned = np.einsum("kab,nb->nak", derivatives, v)
        out[:, :, start + 3 : start + 6] = rotation @ turned
