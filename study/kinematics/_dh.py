"""Modified Denavit-Hartenberg tables and named D-H offsets.

Row ``j = i - 1`` of a :class:`DHTable` holds ``(alpha_{i-1}, a_{i-1}, theta_i, d_i)`` of
link ``i`` (1-based, as in the paper's eq. 2; the chain itself is in
:mod:`study.kinematics._chain`). Angles are in rad, lengths in m.

Example:
    >>> import numpy as np
    >>> from study.kinematics import DHOffsets
    >>> offsets = DHOffsets.zeros()
    >>> offsets.names[14]
    'd_theta_rad[2]'
    >>> x = offsets.to_vector(); x.shape
    (24,)
    >>> float(DHOffsets.from_vector(np.arange(24.0)).d_d_m[5])
    23.0
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from study.errors import ConfigError

N_JOINTS = 6
KINDS = ("alpha", "a", "theta", "d")
UNITS = {"alpha": "rad", "a": "m", "theta": "rad", "d": "m"}


def parameter_names(n_joints: int = N_JOINTS) -> list[str]:
    """The 24 offset names in vector order: ``d_alpha_rad[0..5], d_a_m[..], d_theta_rad[..], d_d_m[..]``."""
    return [f"d_{kind}_{UNITS[kind]}[{j}]" for kind in KINDS for j in range(n_joints)]


@dataclass(frozen=True)
class DHTable:
    """A nominal modified D-H table: four arrays of shape (6,), in rad and m."""

    alpha_rad: np.ndarray
    a_m: np.ndarray
    theta_rad: np.ndarray
    d_m: np.ndarray

    def __post_init__(self) -> None:
        for kind in KINDS:
            name = f"{kind}_{UNITS[kind]}"
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (N_JOINTS,) or not np.all(np.isfinite(value)):
                raise ConfigError(
                    f"D-H column {name}: expected {N_JOINTS} finite numbers, found {value.tolist()}"
                )
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def perturbed(self, offsets: DHOffsets) -> DHTable:
        """The table with ``offsets`` added element-wise."""
        return DHTable(
            self.alpha_rad + offsets.d_alpha_rad,
            self.a_m + offsets.d_a_m,
            self.theta_rad + offsets.d_theta_rad,
            self.d_m + offsets.d_d_m,
        )

    def to_vector(self) -> np.ndarray:
        """Shape (24,): alpha, a, theta, d, in the order of :func:`parameter_names`."""
        return np.concatenate([self.alpha_rad, self.a_m, self.theta_rad, self.d_m])


@dataclass(frozen=True)
class DHOffsets:
    """Small errors of a modified D-H table: Δα, Δa, Δθ, Δd per joint (rad, m).

    Attributes:
        d_alpha_rad: shape (6,), Δα_{i-1} of joints 1..6, rad.
        d_a_m: shape (6,), Δa_{i-1}, m.
        d_theta_rad: shape (6,), Δθ_i, rad.
        d_d_m: shape (6,), Δd_i, m.
    """

    d_alpha_rad: np.ndarray
    d_a_m: np.ndarray
    d_theta_rad: np.ndarray
    d_d_m: np.ndarray

    def __post_init__(self) -> None:
        for kind in KINDS:
            name = f"d_{kind}_{UNITS[kind]}"
            value = np.array(getattr(self, name), dtype=float)
            if value.shape != (N_JOINTS,):
                raise ConfigError(f"{name}: expected shape ({N_JOINTS},), found {value.shape}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    names = tuple(parameter_names())

    @classmethod
    def zeros(cls) -> DHOffsets:
        """No offsets: the nominal table."""
        return cls.from_vector(np.zeros(4 * N_JOINTS))

    @classmethod
    def from_vector(cls, x: np.ndarray) -> DHOffsets:
        """Build from shape (24,) in the order of :func:`parameter_names`."""
        x = np.asarray(x, dtype=float)
        if x.shape != (4 * N_JOINTS,):
            raise ConfigError(f"D-H offset vector: expected shape (24,), found {x.shape}")
        return cls(*x.reshape(4, N_JOINTS))

    def to_vector(self) -> np.ndarray:
        """Shape (24,), in the order of :func:`parameter_names`."""
        return np.concatenate([self.d_alpha_rad, self.d_a_m, self.d_theta_rad, self.d_d_m])

    def as_dict(self) -> dict[str, float]:
        """The offsets by name (order of :func:`parameter_names`), rad and m."""
        return dict(zip(self.names, self.to_vector().tolist(), strict=True))


def parameter_is_angle(n_joints: int = N_JOINTS) -> np.ndarray:
    """Shape (24,) bool: True where the offset is an angle (rad), False for a length (m)."""
    return np.array([UNITS[k] == "rad" for k in KINDS for _ in range(n_joints)])
