"""The chain member at fixed poses, batched over the rows: positions and ∂P/∂x in NumPy.

The measured point of :class:`~study.models.ChainParameterization` is

    P = B · E_f · Π_j (L_j · E_j · M_j(q_j)) · p,   p = tool · (t, 1),

B the base in the measuring device's frame, E_f the frame's error, L_j the nominal link,
E_j the joint's 6-D error Trans(d) · Rz(c) · Ry(b) · Rx(a), M_j the joint's motion along
its own z. The errors depend on x alone, the motions on q alone, so one pass over the
joints with (N, 4, 4) stacks gives every row at once (:func:`chain_at`):

- the prefixes A_j = B · E_f · Π_{k<j} (L_k E_k M_k) · L_j (forward);
- the suffixes v_j = M_j · Π_{k>j} (L_k E_k M_k) · p (backward);
- ∂P/∂(d_j) = R(A_j); ∂P/∂(a_j, b_j, c_j) = R(A_j) · ∂R(E_j) · v_j, the rotation
  derivatives R·Sx, Rz·Ry·Sy·Rx and Sz·R (S the cross-product matrices);
- ∂P/∂t = R(B · E_f · Π_k ...) · R(tool); the frame's error as a joint's, at the base.

This replaces one CasADi call per evaluation and its dense conversion (the CasADi graph
of :meth:`~study.models.BaseParameterization.casadi_at` is kept: the D-H models'
evaluation, and the reference a test checks this against to 1e-12).

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> from study.models import ChainParameterization
    >>> model = ChainParameterization(load_robot("z1"), "unknown", "unknown")
    >>> q, x = np.zeros((2, 6)), np.full(model.n, 1e-3)
    >>> fast, graph = chain_at(model, q), model.casadi_at(q)
    >>> bool(np.allclose(fast.jacobians(x), graph.jacobians(x), rtol=0, atol=1e-12))
    True
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._protocol import AtPoses

#: The cross-product matrices of x, y and z.
_SKEW = np.array(
    [
        [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]],
        [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]],
        [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
    ]
)


def _rotations(e: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rz(c), Ry(b), Rx(a) (each (3, 3)) of the error e = (dx, dy, dz, a, b, c)."""
    ca, sa, cb, sb, cc, sc = (
        np.cos(e[3]),
        np.sin(e[3]),
        np.cos(e[4]),
        np.sin(e[4]),
        np.cos(e[5]),
        np.sin(e[5]),
    )
    rz = np.array([[cc, -sc, 0.0], [sc, cc, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cb, 0.0, sb], [0.0, 1.0, 0.0], [-sb, 0.0, cb]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    return rz, ry, rx


def error_matrix(e: np.ndarray) -> np.ndarray:
    """(4, 4): Trans(dx, dy, dz) · Rz(c) · Ry(b) · Rx(a) for e = (dx, dy, dz, a, b, c)."""
    rz, ry, rx = _rotations(e)
    out = np.eye(4)
    out[:3, :3] = rz @ ry @ rx
    out[:3, 3] = e[:3]
    return out


def error_rotation_derivatives(e: np.ndarray) -> np.ndarray:
    """(3, 3, 3): ∂R/∂a, ∂R/∂b, ∂R/∂c of R = Rz(c) · Ry(b) · Rx(a) (the translation's are I)."""
    rz, ry, rx = _rotations(e)
    return np.stack([rz @ ry @ rx @ _SKEW[0], rz @ ry @ _SKEW[1] @ rx, _SKEW[2] @ rz @ ry @ rx])


def _motions(kinds: tuple[str, ...], q: np.ndarray) -> list[np.ndarray]:
    """Each joint's motion along its own z, (N, 4, 4): a rotation by q_j, or a shift."""
    out = []
    for j, kind in enumerate(kinds):
        m = np.zeros((q.shape[0], 4, 4))
        m[:, 3, 3] = m[:, 2, 2] = 1.0
        if kind == "revolute":
            c, s = np.cos(q[:, j]), np.sin(q[:, j])
            m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1] = c, -s, s, c
        else:
            m[:, 0, 0] = m[:, 1, 1] = 1.0
            m[:, 2, 3] = q[:, j]
        out.append(m)
    return out


def _turned(derivatives: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(N, 3, 3): column k is ∂R/∂(angle k) · v[:, :3], for derivatives (3, 3, 3), v (N, 4)."""
    out = derivatives.reshape(9, 3) @ v[:, :3].T  # (k, a) by rows
    return out.reshape(3, 3, -1).transpose(2, 1, 0)


class _Chain:
    """The chain's pieces at fixed poses; :meth:`forward` and :meth:`jacobians` take x."""

    def __init__(self, model: Any, q: np.ndarray):
        robot = model.robot
        self.n_joints, self.n = robot.n_joints, model.n
        self.links = [np.asarray(link, float) for link in robot.nominal_links]
        self.motions = _motions(tuple(robot.joint_kinds), q)
        self.base = np.asarray(model.base_in_measurement, float)
        self.tool = np.asarray(model.tool_in_flange, float)
        self.frame = model.measurement_frame == "unknown"
        self.marker: int | None = model.marker_index  # where the marker's 3 parameters start

    def _errors(self, x: np.ndarray) -> list[np.ndarray]:
        return [error_matrix(x[6 * j : 6 * j + 6]) for j in range(self.n_joints)]

    def _start(self, x: np.ndarray) -> np.ndarray:
        return self.base @ error_matrix(x[self.n - 6 :]) if self.frame else self.base

    def _point(self, x: np.ndarray) -> np.ndarray:
        k = self.marker
        return self.tool[:, 3].copy() if k is None else self.tool @ np.r_[x[k : k + 3], 1.0]

    def forward(
        self, x: np.ndarray, errors: list[np.ndarray]
    ) -> tuple[list[np.ndarray], np.ndarray]:
        """The prefixes A_j (N, 4, 4) and the last frame (N, 4, 4)."""
        frame: np.ndarray = self._start(x)
        prefixes = []
        for link, error, motion in zip(self.links, errors, self.motions, strict=True):
            prefix = frame @ link
            prefixes.append(prefix)
            frame = (prefix @ error) @ motion
        return prefixes, frame

    def positions(self, x: np.ndarray) -> np.ndarray:
        """(N, 3) the measured points."""
        x = np.asarray(x, float)
        _, frame = self.forward(x, self._errors(x))
        return frame[:, :3, :] @ self._point(x)

    def jacobians(self, x: np.ndarray) -> np.ndarray:
        """(N, 3, n): ∂P/∂x, the joints' six columns each, then the marker's, the frame's."""
        x = np.asarray(x, float)
        errors = self._errors(x)
        prefixes, frame = self.forward(x, errors)
        out = np.zeros((frame.shape[0], 3, self.n))
        v = self.motions[-1] @ self._point(x)  # (N, 4): v_j of the last joint
        for j in range(self.n_joints - 1, -1, -1):
            rotation = prefixes[j][..., :3, :3]
            out[:, :, 6 * j : 6 * j + 3] = rotation
            turned = _turned(error_rotation_derivatives(x[6 * j : 6 * j + 6]), v)
            out[:, :, 6 * j + 3 : 6 * j + 6] = rotation @ turned
            v = v @ (self.links[j] @ errors[j]).T
            if j:
                v = (self.motions[j - 1] @ v[:, :, None])[:, :, 0]
        if self.marker is not None:
            k = self.marker
            out[:, :, k : k + 3] = frame[:, :3, :3] @ self.tool[:3, :3]
        if self.frame:
            e = x[self.n - 6 :]
            out[:, :, self.n - 6 : self.n - 3] = self.base[:3, :3]
            turned = _turned(error_rotation_derivatives(e), v)
            out[:, :, self.n - 3 :] = self.base[:3, :3] @ turned
        return out


def chain_at(model: Any, q: np.ndarray) -> AtPoses:
    """A :class:`~study.models.ChainParameterization` at poses q (N, n_joints), in NumPy.

    Args:
        model: the complete chain model (its parameter layout: 6 per joint, the
            marker's 3 if unknown, the frame's 6 if unknown).
        q: (N, n_joints) joint values, rad (m for a prismatic joint).

    Returns:
        ``positions(x)`` (N, 3), m, and ``jacobians(x)`` (N, 3, n).
    """
    pieces = _Chain(model, np.atleast_2d(np.asarray(q, dtype=float)))
    return AtPoses(pieces.positions, pieces.jacobians)
