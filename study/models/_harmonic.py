"""Transmission errors that depend on the joint angle: :class:`HarmonicModel`.

A gear train's error repeats with the joint's turn: the link sits at

    q_i ← q_i + Σ_k (a_ik cos(k q_i) + b_ik sin(k q_i)),   k = 1..K,

for each joint i (rad). The wrapped model (any :class:`~study.models.KinematicModel`:
``dh``, ``complete``, a subset, a serial arm's, a compliant one) is evaluated at those
angles. The parameters are the wrapped model's, then ``harmonic_j{i}_cos{k}_rad`` and
``harmonic_j{i}_sin{k}_rad``. ∂P/∂a_ik = (∂P/∂q_i)(q')·cos(k q_i): the joint's column of
the position Jacobian. Where the wrapped model is a member of the family
(:class:`~study.models.BaseParameterization`, or a
:class:`~study.models.SubsetParameterization` of one) that column is its CasADi graph's
exact derivative (:meth:`~study.models.BaseParameterization.joint_jacobians`, one mapped
evaluation); for any other wrapped model, central differences of its positions (exact
enough for Gauss-Newton, 2·n_joints evaluations). A constant (k = 0) term would be
the joint's zero offset; k ≥ 1 terms average to zero over a turn, and the
identifiability analysis says which the poses separate.

A payload column (q of shape (N, n + 1), a compliant base) passes through untouched.

The amplitudes carry a prior in every fit: in the MAP fit (a chain model's,
:meth:`map_sigma`: :data:`HARMONIC_PRIOR` each, against
:data:`study.calibration.MAP_NOISE_M`) and in the least-squares fit as Tikhonov rows
(:meth:`term_prior_sigma`, :class:`~study.models.WithTermPrior`: :data:`HARMONIC_PRIOR`
/ k² for the k-th harmonic, weighed against the fit's own noise). Free, the harmonics of
joints whose training range is far short of a turn fit the rows with amplitudes that
cancel (the real UR5 grid: up to 1.17 rad) and extrapolate beyond the range at
millimetres (docs/real-data.md, "Beyond the training postures").

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> from study.models import Parameterization
    >>> model = HarmonicModel(Parameterization(load_robot("ur5"), "complete"), 2)
    >>> model.n, model.names[-1]
    (66, 'harmonic_j6_sin2_rad')
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

from ._parameterization import BaseParameterization
from ._protocol import AtPoses, KinematicModel, WithInputs
from ._subset import SubsetParameterization
from ._wrapper import Extension

#: ``(q, x) -> (∂P/∂x (N, 3, n), ∂P/∂q (N, 3, n_joints))`` of a model, exact.
JointJacobians = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]

#: Prior σ of a harmonic amplitude, rad (a few mrad: a geared joint's transmission error).
HARMONIC_PRIOR = 2e-3
#: Fixed-point steps of :meth:`HarmonicModel.encoder_angles`.
ENCODER_STEPS = 8
#: Step of the central differences for ∂P/∂q, rad.
JOINT_STEP = 1e-6


def exact_joint_jacobians(model: KinematicModel) -> JointJacobians | None:
    """``model``'s exact ∂P/∂x and ∂P/∂q where its type offers them, else None.

    A :class:`~study.models.BaseParameterization`'s
    :meth:`~study.models.BaseParameterization.jacobians_with_joints`; a
    :class:`~study.models.SubsetParameterization`'s is its base's at the full vector, its
    free columns.
    """
    if isinstance(model, BaseParameterization):
        return model.jacobians_with_joints
    if isinstance(model, SubsetParameterization):
        inner = exact_joint_jacobians(model.base)
        if inner is not None:
            return partial(_subset_jacobians, inner, model)
    return None


def _subset_jacobians(
    inner: JointJacobians, model: SubsetParameterization, q: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A subset's ∂P/∂x and ∂P/∂q from its base's (``inner``) at the full vector."""
    jx, jq = inner(q, model.full(x))
    return jx[:, :, model.index], jq


class HarmonicModel(Extension):
    """A model whose joints carry angle harmonics: see the module docstring.

    Args:
        base: the wrapped model.
        order: K, the highest harmonic (>= 1).
        n_joints: the joints (default: the robot's).
    """

    def __init__(self, base: KinematicModel, order: int, n_joints: int | None = None):
        self.base = base
        self.order = int(order)
        self.n_joints = int(n_joints if n_joints is not None else base.robot.n_joints)
        self.n_base = base.n
        self.names = tuple(base.names) + tuple(
            f"harmonic_j{i + 1}_{kind}{k}_rad"
            for i in range(self.n_joints)
            for k in range(1, self.order + 1)
            for kind in ("cos", "sin")
        )
        count = len(self.names) - self.n_base
        self.units = tuple(base.units) + ("rad",) * count
        self.is_angle = np.r_[np.asarray(base.is_angle), np.ones(count, bool)]
        self.n = self.n_base + count
        self._exact = exact_joint_jacobians(base)

    def _basis(self, q: np.ndarray) -> np.ndarray:
        """Shape (N, n_joints, 2K): cos(k q_i), sin(k q_i) interleaved per k."""
        angles = np.asarray(q, float)[:, : self.n_joints, None]
        k = np.arange(1, self.order + 1)
        out = np.empty(angles.shape[:2] + (2 * self.order,))
        out[..., 0::2] = np.cos(k * angles)
        out[..., 1::2] = np.sin(k * angles)
        return out

    def shifted(self, q: np.ndarray, x: np.ndarray, basis: np.ndarray | None = None) -> np.ndarray:
        """The poses with each joint moved by its harmonics (a payload column kept).

        ``basis``: :meth:`_basis` of q where the caller has it (:meth:`at` keeps it).
        """
        q = np.atleast_2d(np.asarray(q, float))
        basis = self._basis(q) if basis is None else basis
        amplitudes = np.asarray(x, float)[self.n_base :].reshape(self.n_joints, -1)
        out = q.copy()
        out[:, : self.n_joints] += np.einsum("njk,jk->nj", basis, amplitudes)
        return out

    def encoder_angles(self, q_link: np.ndarray, x: np.ndarray) -> np.ndarray:
        """The encoder angles (n_joints,) whose shifted angles are ``q_link``: q = q_link − h(q).

        A fixed point: the harmonics' slope is a few mrad, so each step gains three digits.
        """
        q = np.array(q_link, float)[None, : self.n_joints]
        for _ in range(ENCODER_STEPS):
            q = q_link[None, : self.n_joints] - (self.shifted(q, x) - q)
        return q[0]

    def positions(
        self, q: np.ndarray, x: np.ndarray, basis: np.ndarray | None = None
    ) -> np.ndarray:
        """Shape (N, 3): the measured points at poses q (``basis`` as :meth:`shifted`'s)."""
        moved = self.shifted(q, x, basis)
        return self.base.positions(moved, np.asarray(x, float)[: self.n_base])

    def _exact_at(self, q: np.ndarray) -> JointJacobians | None:
        """The wrapped model's exact derivatives where they serve poses q (no extra column)."""
        return self._exact if q.shape[1] == self.n_joints else None

    def joint_jacobians(self, q: np.ndarray, xb: np.ndarray) -> np.ndarray:
        """Shape (N, 3, n_joints): ∂P/∂q of the wrapped model at q (module docstring)."""
        exact = self._exact_at(q)
        return self.central_joint_jacobians(q, xb) if exact is None else exact(q, xb)[1]

    def central_joint_jacobians(self, q: np.ndarray, xb: np.ndarray) -> np.ndarray:
        """Shape (N, 3, n_joints): ∂P/∂q of the wrapped model at q, central differences."""
        out = np.empty((q.shape[0], 3, self.n_joints))
        for i in range(self.n_joints):
            step = np.zeros(q.shape[1])
            step[i] = JOINT_STEP
            ahead, behind = self.base.positions(q + step, xb), self.base.positions(q - step, xb)
            out[:, :, i] = (ahead - behind)[:, :3] / (2 * JOINT_STEP)
        return out

    def jacobians(
        self, q: np.ndarray, x: np.ndarray, basis: np.ndarray | None = None
    ) -> np.ndarray:
        """Shape (N, 3, n): the wrapped model's columns at the shifted poses, then the harmonics'."""
        q = np.atleast_2d(np.asarray(q, float))
        basis = self._basis(q) if basis is None else basis
        xb = np.asarray(x, float)[: self.n_base]
        moved = self.shifted(q, x, basis)
        exact = self._exact_at(moved)
        if exact is not None:
            geometric, joint = exact(moved, xb)
        else:
            geometric, joint = (
                self.base.jacobians(moved, xb),
                self.central_joint_jacobians(moved, xb),
            )
        columns = joint[:, :, :, None] * basis[:, None, :, :]
        return np.concatenate([geometric[:, :3], columns.reshape(q.shape[0], 3, -1)], axis=2)

    def at(self, q: np.ndarray) -> AtPoses:
        """This model at fixed poses q (their harmonics' basis computed once)."""
        q = np.atleast_2d(np.asarray(q, float))
        basis = self._basis(q)
        return AtPoses(lambda x: self.positions(q, x, basis), lambda x: self.jacobians(q, x, basis))

    def batch(self, q: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        """Parameter sets (P, n) to positions (P, N, 3), for the GA: first order in the harmonics."""
        q = np.atleast_2d(np.asarray(q, float))
        positions_of = self.base.batch(q)
        joint = self.joint_jacobians(q, np.zeros(self.n_base))
        basis = self._basis(q)

        def evaluate(x: np.ndarray) -> np.ndarray:
            x = np.atleast_2d(np.asarray(x, float))
            amplitudes = x[:, self.n_base :].reshape(len(x), self.n_joints, -1)
            shift = np.einsum("njk,pjk->pnj", basis, amplitudes)
            return positions_of(x[:, : self.n_base]) + np.einsum("nkj,pnj->pnk", joint, shift)

        return evaluate

    def prior_sigma(self, length_m: float, angle_rad: float) -> np.ndarray:
        """Shape (n,): the wrapped model's prior sigmas, then :data:`HARMONIC_PRIOR`."""
        return np.r_[
            self.base.prior_sigma(length_m, angle_rad),
            np.full(self.n - self.n_base, HARMONIC_PRIOR),
        ]

    def own_prior_sigma(self) -> np.ndarray:
        """The harmonics' MAP prior σ: :data:`HARMONIC_PRIOR` each."""
        return np.full(self.n - self.n_base, HARMONIC_PRIOR)

    def own_term_prior_sigma(self) -> np.ndarray:
        """The harmonics' prior σ in a least-squares fit: :data:`HARMONIC_PRIOR` / k² for order k.

        A smooth transmission error: the Fourier amplitudes of an error with a bounded
        second derivative fall at least as 1/k².
        """
        k = np.repeat(np.arange(1, self.order + 1), 2)  # cos k, sin k
        return np.tile(HARMONIC_PRIOR / k**2, self.n_joints)

    def inputs(self, q: np.ndarray, payload_kg: np.ndarray) -> np.ndarray:
        """The poses the wrapped model takes (with payloads for a compliant one)."""
        return self.base.inputs(q, payload_kg) if isinstance(self.base, WithInputs) else q

    def describe(self) -> dict[str, Any]:
        """The wrapped model's description, with the harmonics'."""
        out = dict(self.base.describe())
        out.update(n_parameters=self.n, harmonics={"order": self.order, "joints": self.n_joints})
        return out
