"""What a model that wraps another passes through: the robot, its frames, its kind.

:class:`SubsetParameterization`, :class:`WithOrientation` and :class:`CompliantModel`
change what is fitted; the robot, the kind of model and the measurement frame and tool
point stay the wrapped model's. :class:`Wrapper` holds those explicit pass-throughs once
(no ``__getattr__`` forwarding: every member of :class:`KinematicModel` is spelt out);
:class:`Extension`, the rigid geometry of a wrapper that appends terms of its own.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ._protocol import WithPrior, WithTermPrior

if TYPE_CHECKING:
    import pinocchio as pin

    from study.kinematics import DHOffsets, Robot


class Wrapper:
    """The wrapped model ``base``'s robot, kind and frames, passed through.

    Attributes:
        base: the wrapped model (a :class:`study.models.KinematicModel`).
    """

    base: Any

    @property
    def robot(self) -> Robot:
        """The robot modelled."""
        return self.base.robot

    @property
    def kind(self) -> str:
        """``"dh"`` or ``"complete"``."""
        return self.base.kind

    @property
    def measurement_frame(self) -> str:
        """``"known"`` or ``"unknown"``."""
        return self.base.measurement_frame

    @property
    def tool_point(self) -> str:
        """``"known"`` or ``"unknown"``."""
        return self.base.tool_point

    @property
    def base_in_measurement(self) -> np.ndarray:
        """(4, 4): the base frame in the measuring device's frame at x = 0."""
        return self.base.base_in_measurement

    @property
    def tool_in_flange(self) -> np.ndarray:
        """(4, 4): the measured point's frame in D-H frame 6 at x = 0."""
        return self.base.tool_in_flange


class Extension(Wrapper):
    """A wrapper whose parameters are the wrapped model's, then terms of its own.

    x = (x_base, x_own): the first ``n_base`` entries are the wrapped model's. The rigid
    geometry (links, Pinocchio model, measurement frame, D-H offsets) is the wrapped
    model's at x_base: :class:`~study.models.CompliantModel`,
    :class:`~study.models.HarmonicModel` and :class:`~study.models.DriftModel` add terms
    that move the measured point without changing it.

    Attributes:
        n_base: the wrapped model's parameter count.
        n: the parameter count, the wrapped model's and the own terms'.
    """

    n_base: int
    n: int

    def own_prior_sigma(self) -> np.ndarray:
        """Shape (n − n_base,): the MAP prior σ of the wrapper's own terms (inf: free)."""
        raise NotImplementedError

    def map_sigma(self) -> np.ndarray | None:
        """Shape (n,): the wrapped model's MAP prior σ, then the own terms'; or None (no prior)."""
        sigma = self.base.map_sigma() if isinstance(self.base, WithPrior) else None
        return None if sigma is None else np.r_[sigma, self.own_prior_sigma()]

    def own_term_prior_sigma(self) -> np.ndarray:
        """Shape (n − n_base,): the own terms' prior σ in a least-squares fit (inf: free)."""
        return np.full(self.n - self.n_base, np.inf)

    def term_prior_sigma(self) -> np.ndarray:
        """Shape (n,): the wrapped model's least-squares prior σ, then the own terms' (inf: free)."""
        base = (
            self.base.term_prior_sigma()
            if isinstance(self.base, WithTermPrior)
            else np.full(self.n_base, np.inf)
        )
        return np.r_[base, self.own_term_prior_sigma()]

    def geometric(self, x: np.ndarray) -> np.ndarray:
        """Shape (n_base,): the wrapped model's parameters in x."""
        return np.asarray(x, float)[: self.n_base]

    def links(self, x: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """The wrapped model's link transforms (4, 4) and tool (4, 4) for x."""
        return self.base.links(self.geometric(x))

    def pinocchio_model(self, x: np.ndarray) -> pin.Model:
        """The wrapped model's rigid Pinocchio model for x (the extra terms are not in it)."""
        return self.base.pinocchio_model(self.geometric(x))

    def measurement_frame_pose(self, x: np.ndarray) -> np.ndarray:
        """(4, 4): the robot's base frame in the measuring device's frame, for x."""
        return self.base.measurement_frame_pose(self.geometric(x))

    def offsets(self, x: np.ndarray) -> DHOffsets | None:
        """The D-H offsets in x (``dh`` model), else None."""
        return self.base.offsets(self.geometric(x))
