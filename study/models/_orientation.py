"""A calibration model fitted to measured orientations as well as points."""

from __future__ import annotations

import numpy as np

from ._parameterization import AtPoses, Parameterization


class WithOrientation:
    """A parameterization whose "measurements" are the point and the weighted rotation.

    Each pose gives 12 numbers: the measured point (m) and ``weight_m`` times the 9 entries
    of the measured rotation matrix, so that a rotation error of θ rad counts about as
    √2·θ·weight_m metres. The fit then sees orientations too: with them, the tool frame's
    rotation becomes identifiable. Everything else is the wrapped model's.

    Args:
        model: a :class:`Parameterization`.
        weight_m: metres a 1-rad rotation error counts as.
    """

    def __init__(self, model: Parameterization, weight_m: float):
        self.base, self.weight_m = model, float(weight_m)

    def __getattr__(self, name):
        return getattr(self.base, name)

    def _weighted(self, values: np.ndarray) -> np.ndarray:
        scale = np.r_[np.ones(3), np.full(9, self.weight_m)]
        return (
            values * scale.reshape((1,) * (values.ndim - 1) + (12,))
            if values.shape[-1] == 12
            else values
        )

    def positions(self, q, x):
        """Shape (N, 12): point and weighted rotation entries."""
        return self._weighted(self.base.poses(q, x))

    def jacobians(self, q, x):
        """Shape (N, 12, n)."""
        scale = np.r_[np.ones(3), np.full(9, self.weight_m)]
        return self.base.pose_jacobians(q, x) * scale[None, :, None]

    def batch(self, q):
        poses = self.base.pose_batch(q)
        return lambda x: self._weighted(poses(x))

    def at(self, q) -> AtPoses:
        """This model at fixed poses: ``positions(x)`` (N, 12), ``jacobians(x)`` (N, 12, n)."""
        return AtPoses(lambda x: self.positions(q, x), lambda x: self.jacobians(q, x))

    def targets(self, positions_m: np.ndarray, quaternions: np.ndarray) -> np.ndarray:
        """Shape (N, 12): the measured point and weighted rotation entries, from wxyz quaternions."""
        from scipy.spatial.transform import Rotation

        xyzw = np.column_stack([quaternions[:, 1:], quaternions[:, :1]])
        rotations = Rotation.from_quat(xyzw).as_matrix().reshape(-1, 9)
        return np.column_stack([positions_m, self.weight_m * rotations])
