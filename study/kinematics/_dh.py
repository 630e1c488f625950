"""Modified Denavit-Hartenberg tables, named D-H offsets, and the batched chain.

Link ``i`` (1-based, as in the paper's eq. 2) is

    Rx(alpha_{i-1}) · Dx(a_{i-1}) · Rz(theta_i + q_i) · Dz(d_i),

and row ``j = i - 1`` of a :class:`DHTable` holds ``(alpha_{i-1}, a_{i-1}, theta_i, d_i)``.
Angles are in rad, lengths in m.

The chain is written once, in :func:`chain`, with nothing but ``*`` and ``+`` on the
rotation columns, so that the same code runs on NumPy arrays of any batch shape and on
CasADi symbols (see :mod:`study.errormodel`). Tests check it against Pinocchio.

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
        return dict(zip(self.names, self.to_vector().tolist(), strict=True))


def parameter_is_angle(n_joints: int = N_JOINTS) -> np.ndarray:
    """Shape (24,) bool: True where the offset is an angle (rad), False for a length (m)."""
    return np.array([UNITS[k] == "rad" for k in KINDS for _ in range(n_joints)])


def chain(cos_alpha, sin_alpha, a, d, cos_phi, sin_phi, sqrt_one=None):
    """Compose the six modified-D-H links, column by column.

    Works on NumPy arrays (any broadcastable batch shape) and on CasADi symbols alike.

    Args:
        cos_alpha, sin_alpha, a, d: sequences of 6 (batch-shaped) values: cos α_{i-1},
            sin α_{i-1}, a_{i-1} in m, d_i in m.
        cos_phi, sin_phi: sequences of 6 values: cos and sin of θ_i + q_i.

    Returns:
        ``(r0, r1, r2, t)``: the columns of the rotation of frame 6 in frame 0 and its
        origin, each a list of 3 components (batch-shaped), in m.
    """
    one, zero = 1.0, 0.0
    r0 = [one, zero, zero]
    r1 = [zero, one, zero]
    r2 = [zero, zero, one]
    t = [zero, zero, zero]
    for i in range(len(a)):
        ca, sa, cp, sp = cos_alpha[i], sin_alpha[i], cos_phi[i], sin_phi[i]
        u = [ca * r1[k] + sa * r2[k] for k in range(3)]
        w = [ca * r2[k] - sa * r1[k] for k in range(3)]
        t = [t[k] + a[i] * r0[k] + d[i] * w[k] for k in range(3)]
        r0, r1 = (
            [cp * r0[k] + sp * u[k] for k in range(3)],
            [cp * u[k] - sp * r0[k] for k in range(3)],
        )
        r2 = w
    return r0, r1, r2, t


def batched_tool_positions(
    table: DHTable, q: np.ndarray, offsets: np.ndarray, tool_point_m: np.ndarray | None = None
) -> np.ndarray:
    """Tool positions for many offset vectors at many configurations, in NumPy.

    The joint trigonometry is computed once per pose and shared by every offset vector.

    Args:
        table: the nominal D-H table.
        q: shape (N, 6), joint angles in rad.
        offsets: shape (P, 24), D-H offset vectors (order of :func:`parameter_names`).
        tool_point_m: shape (3,), the tool point in D-H frame 6, m (default: its origin).

    Returns:
        Shape (P, N, 3): positions in the base frame, m.
    """
    q = np.asarray(q, dtype=float)
    offsets = np.atleast_2d(np.asarray(offsets, dtype=float))
    nominal = table.to_vector()
    p = offsets + nominal  # (P, 24)
    alpha, a, theta, d = (p[:, k * N_JOINTS : (k + 1) * N_JOINTS] for k in range(4))
    cq, sq = np.cos(q), np.sin(q)  # (N, 6), shared by the population
    ct, st = np.cos(theta), np.sin(theta)  # (P, 6)
    ca, sa = np.cos(alpha), np.sin(alpha)
    cos_phi = [ct[:, i, None] * cq[None, :, i] - st[:, i, None] * sq[None, :, i] for i in range(6)]
    sin_phi = [st[:, i, None] * cq[None, :, i] + ct[:, i, None] * sq[None, :, i] for i in range(6)]
    col = [[x[:, i, None] for i in range(N_JOINTS)] for x in (ca, sa, a, d)]
    r0, r1, r2, t = chain(*col, cos_phi, sin_phi)
    shape = (offsets.shape[0], q.shape[0])
    out = np.empty(shape + (3,))
    for k in range(3):
        value = t[k]
        if tool_point_m is not None:
            value = (
                value + tool_point_m[0] * r0[k] + tool_point_m[1] * r1[k] + tool_point_m[2] * r2[k]
            )
        out[..., k] = value
    return out


def link_transform(alpha: float, a: float, theta: float, d: float) -> np.ndarray:
    """Shape (4, 4): Rx(alpha) Dx(a) Rz(theta) Dz(d), the homogeneous link transform."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array(
        [
            [ct, -st, 0.0, a],
            [ca * st, ca * ct, -sa, -sa * d],
            [sa * st, sa * ct, ca, ca * d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def frame_poses(table: DHTable, q: np.ndarray) -> list[np.ndarray]:
    """The poses of D-H frames 1..6 in frame 0 at one configuration.

    Args:
        table: a D-H table (already perturbed if wanted).
        q: shape (6,), rad.

    Returns:
        Six arrays of shape (4, 4).
    """
    pose = np.eye(4)
    poses = []
    for i in range(N_JOINTS):
        pose = pose @ link_transform(
            table.alpha_rad[i], table.a_m[i], table.theta_rad[i] + q[i], table.d_m[i]
        )
        poses.append(pose)
    return poses
