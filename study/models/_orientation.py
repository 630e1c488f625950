"""A calibration model fitted to measured orientations as well as points."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from study.kinematics import DHOffsets

from ._dh_parameterization import Parameterization
from ._parameterization import Batch
from ._protocol import AtPoses
from ._wrapper import Wrapper


class WithOrientation(Wrapper):
    """A parameterization whose "measurements" are the point and the weighted rotation.

    Each pose gives 12 numbers: the measured point (m) and ``weight_m`` times the 9 entries
    of the measured rotation matrix, so that a rotation error of θ rad counts about as
    √2·θ·weight_m metres. The fit then sees orientations too: with them, the tool frame's
    rotation becomes identifiable. Everything else is the wrapped model's. Implements
    :class:`study.models.KinematicModel`.

    Args:
        model: a :class:`Parameterization`.
        weight_m: metres a 1-rad rotation error counts as.
    """

    def __init__(self, model: Parameterization, weight_m: float):
        self.base, self.weight_m = model, float(weight_m)
        self._scale = np.r_[np.ones(3), np.full(9, self.weight_m)]

    @property
    def names(self) -> tuple[str, ...]:
        """The parameter names."""
        return self.base.names

    @property
    def units(self) -> tuple[str, ...]:
        """The parameter units."""
        return self.base.units

    @property
    def is_angle(self) -> np.ndarray:
        """Shape (n,) bool: which parameters are angles."""
        return self.base.is_angle

    @property
    def n(self) -> int:
        """The number of parameters."""
        return self.base.n

    def _weighted(self, values: np.ndarray) -> np.ndarray:
        if values.shape[-1] != 12:
            return values
        return values * self._scale.reshape((1,) * (values.ndim - 1) + (12,))

    def positions(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 12): point and weighted rotation entries."""
        return self._weighted(self.base.poses(q, x))

    def jacobians(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Shape (N, 12, n)."""
        return self.base.pose_jacobians(q, x) * self._scale[None, :, None]

    def batch(self, q: np.ndarray) -> Batch:
        """A function mapping parameter sets (P, n) to (P, N, 12), for the GA."""
        poses = self.base.pose_batch(q)
        return lambda x: self._weighted(poses(x))

    def at(self, q: np.ndarray) -> AtPoses:
        """This model at fixed poses: ``positions(x)`` (N, 12), ``jacobians(x)`` (N, 12, n)."""
        return AtPoses(lambda x: self.positions(q, x), lambda x: self.jacobians(q, x))

    def targets(self, positions_m: np.ndarray, quaternions: np.ndarray) -> np.ndarray:
        """Shape (N, 12): the measured point and weighted rotation entries, from wxyz quaternions."""
        from scipy.spatial.transform import Rotation

        xyzw = np.column_stack([quaternions[:, 1:], quaternions[:, :1]])
        rotations = Rotation.from_quat(xyzw).as_matrix().reshape(-1, 9)
        return np.column_stack([positions_m, self.weight_m * rotations])

    # what the parameters mean: the wrapped model's
    def prior_sigma(self, length_m: float, angle_rad: float) -> np.ndarray:
        """Shape (n,): the prior sigma of each parameter, in its own unit."""
        return self.base.prior_sigma(length_m, angle_rad)

    def links(self, x: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """The six link transforms (4, 4) and the tool in D-H frame 6 (4, 4), for x."""
        return self.base.links(x)

    def pinocchio_model(self, x: np.ndarray) -> pin.Model:
        """A Pinocchio model of the robot with parameters x."""
        return self.base.pinocchio_model(x)

    def measurement_frame_pose(self, x: np.ndarray) -> np.ndarray:
        """(4, 4): the robot's base frame in the measuring device's frame, for x."""
        return self.base.measurement_frame_pose(x)

    def offsets(self, x: np.ndarray) -> DHOffsets | None:
        """The D-H offsets in x (``dh`` model), else None."""
        return self.base.offsets(x)

    def describe(self) -> dict[str, Any]:
        """The wrapped model's description."""
        return self.base.describe()
