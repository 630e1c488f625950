"""Fast batched tool positions of a modified-D-H chain, for a population × poses batch.

The genetic algorithm evaluates the same N measurement poses for a whole population of
P offset vectors, generation after generation. :class:`BatchedFK` takes the poses once
(their joint cosines and sines are computed in the constructor and shared by every
offset vector) and then returns the (P, N, 3) tool positions for any population.

The tool point is carried back through the links, from D-H frame 6 to frame 0, instead of
composing 4 × 4 transforms: link ``i`` maps a point ``(x, y, z)`` of frame ``i`` to frame
``i - 1`` as

    Rz(φ_i) · Dz(d_i):  (cφ·x − sφ·y,  sφ·x + cφ·y,  z + d_i)
    Rx(α_{i-1}) · Dx(a_{i-1}):  (x + a_{i-1},  cα·y − sα·z,  sα·y + cα·z)

with ``cφ = cos θ_i·cos q_i − sin θ_i·sin q_i`` (and ``sφ`` likewise), about 20 flops per
link. That is :func:`study.kinematics.carry_point` of the D-H chain (the NumPy backend
runs exactly that), checked against :func:`study.kinematics.chain` and Pinocchio in
``tests/test_fastfk.py``.

Two backends run the same arithmetic in the same order, so they agree to the rounding of
the sines and cosines of the perturbed α and θ (libm's in C, NumPy's otherwise):

* ``"c"``: a small C kernel (:mod:`study.kinematics._kernel`: compiled at first use and
  cached, loaded with :mod:`ctypes`, which releases the GIL during the call). A large population is split across ``threads`` POSIX threads by rows (each thread
  gets at least :data:`MIN_POSITIONS_PER_THREAD` positions); each (p, n) is computed by
  the same code whatever the split, so results do not depend on ``threads``.
* ``"numpy"``: the same recursion on (P, N) arrays. It is used, with one warning per
  process, when no C compiler works, and can be forced with ``backend="numpy"`` or the
  environment variable ``STUDY_FASTFK_BACKEND=numpy``.

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> from study.kinematics import batched_fk
    >>> robot = load_robot("ur5")
    >>> fk = batched_fk(robot.dh, np.zeros((2, 6)), robot.tool_in_flange[:3, 3])
    >>> fk.positions(np.zeros((3, 24))).shape
    (3, 2, 3)
    >>> fk.positions(np.zeros(24))[0, 0].round(5)
    array([-0.81725, -0.19145, -0.00549])
"""

from __future__ import annotations

import os
import warnings

import numpy as np

from study.errors import ConfigError

from . import _kernel
from ._chain import carry_point
from ._dh import N_JOINTS, DHTable
from ._kernel import CACHE_ENV, Kernel, build_kernel, cache_dir, default_kernel, find_compiler
from ._transforms import NUMPY, dh_factors

__all__ = [
    "BACKENDS",
    "BACKEND_ENV",
    "CACHE_ENV",
    "MIN_POSITIONS_PER_THREAD",
    "N_PARAMETERS",
    "BatchedFK",
    "Kernel",
    "batched_fk",
    "build_kernel",
    "cache_dir",
    "default_kernel",
    "find_compiler",
]

BACKENDS = ("auto", "c", "numpy")
BACKEND_ENV = "STUDY_FASTFK_BACKEND"
N_PARAMETERS = 4 * N_JOINTS
# The C backend starts its threads per call: no pool lives between calls, so nothing spins
# between GA generations and a fork is always safe (GNU OpenMP hangs in a forked child).
# A thread start costs 35-50 µs, and on a small VM a sleeping vCPU takes 0.2-0.5 ms to pick
# the new thread up, which is the time of 20 000-60 000 positions; measured on a 2-vCPU VM,
# two threads win only from a few 100 000 positions on. Each thread is therefore given at
# least this many positions, and a smaller batch runs on the calling thread alone. The split
# never changes the results.
MIN_POSITIONS_PER_THREAD = 131072

_warned = False


def _warn_fallback(reason: str) -> None:
    global _warned
    if not _warned:
        _warned = True
        warnings.warn(
            f"study.fastfk: using the NumPy backend (slower): {reason}",
            RuntimeWarning,
            stacklevel=3,
        )


class BatchedFK:
    """Tool positions of many D-H offset vectors at one fixed set of poses.

    Args:
        table: the nominal D-H table.
        q: shape (N, 6), the joint angles of the poses, rad.
        tool_point_m: shape (3,), the tool point in D-H frame 6, m (default: its origin).
            For a :class:`study.robot.Robot` this is ``robot.tool_in_flange[:3, 3]``.
        threads: how many threads the C backend may split the population across (≥ 1);
            each gets at least :data:`MIN_POSITIONS_PER_THREAD` positions, so a GA-sized
            batch runs on the calling thread. The results do not depend on it.
        backend: ``"auto"`` (C if a compiler works, else NumPy with a warning), ``"c"``
            (raise :class:`study.errors.ConfigError` if unavailable) or ``"numpy"``. The
            environment variable ``STUDY_FASTFK_BACKEND`` overrides ``"auto"``.

    Attributes:
        backend: ``"c"`` or ``"numpy"``, the one in use.
        n_poses: N.
        threads: as given.
    """

    def __init__(
        self,
        table: DHTable,
        q: np.ndarray,
        tool_point_m: np.ndarray | None = None,
        threads: int = 2,
        backend: str = "auto",
    ):
        q = np.asarray(q, dtype=float)
        if q.ndim != 2 or q.shape[1] != N_JOINTS:
            raise ConfigError(f"BatchedFK: q must have shape (N, {N_JOINTS}), found {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ConfigError("BatchedFK: q holds non-finite joint angles")
        tool = np.zeros(3) if tool_point_m is None else np.array(tool_point_m, dtype=float)
        if tool.shape != (3,) or not np.all(np.isfinite(tool)):
            raise ConfigError(f"BatchedFK: tool_point_m must be 3 finite numbers, found {tool}")
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
            raise ConfigError(f"BatchedFK: threads must be an integer ≥ 1, found {threads!r}")
        if backend == "auto":
            backend = os.environ.get(BACKEND_ENV, "auto").strip().lower() or "auto"
        if backend not in BACKENDS:
            raise ConfigError(
                f"BatchedFK: backend {backend!r} unknown (from argument or ${BACKEND_ENV}); "
                f"expected one of {', '.join(BACKENDS)}"
            )
        self.table = table
        self.n_poses = q.shape[0]
        self.threads = int(threads)
        self.tool_point_m = tool
        self._nominal = table.to_vector()
        # Shared by the whole population: (6, N), joint-major so that the kernel reads
        # consecutive poses.
        self._cq = np.ascontiguousarray(np.cos(q).T)
        self._sq = np.ascontiguousarray(np.sin(q).T)
        self._kernel = None
        if backend in ("auto", "c"):
            self._kernel = default_kernel()
            if self._kernel is None:
                if backend == "c":
                    raise ConfigError(
                        f"BatchedFK: C backend unavailable: {_kernel.default_kernel_error()}"
                    )
                _warn_fallback(_kernel.default_kernel_error() or "no C kernel")
        self.backend = "c" if self._kernel is not None else "numpy"

    def _parameters(self, offsets: np.ndarray) -> np.ndarray:
        """Shape (P, 24), C-contiguous: the perturbed tables, rad and m."""
        offsets = np.asarray(offsets, dtype=float)
        if offsets.ndim == 1:
            offsets = offsets[None, :]
        if offsets.ndim != 2 or offsets.shape[1] != N_PARAMETERS:
            raise ConfigError(
                f"BatchedFK.positions: offsets must have shape (P, {N_PARAMETERS}), "
                f"found {offsets.shape}"
            )
        return np.ascontiguousarray(offsets + self._nominal)

    def positions(self, offsets: np.ndarray) -> np.ndarray:
        """Tool positions for every offset vector at every pose.

        Args:
            offsets: shape (P, 24) (or (24,) for P = 1), D-H offsets in the order of
                :func:`study.dh.parameter_names`, rad and m.

        Returns:
            Shape (P, N, 3): tool positions in D-H frame 0 (the robot's base frame), m.
        """
        par = self._parameters(offsets)
        n_sets = par.shape[0]
        out = np.empty((n_sets, self.n_poses, 3))
        if self._kernel is None:
            self._numpy_positions(par, out)
            return out
        if n_sets and self.n_poses:
            threads = min(self.threads, max(1, n_sets * self.n_poses // MIN_POSITIONS_PER_THREAD))
            self._kernel.positions(
                n_sets,
                self.n_poses,
                self._cq.ctypes.data,
                self._sq.ctypes.data,
                par.ctypes.data,
                self.tool_point_m.ctypes.data,
                out.ctypes.data,
                threads,
            )
        return out

    def _numpy_positions(self, par: np.ndarray, out: np.ndarray) -> None:
        """The C kernel's arithmetic in NumPy: :func:`carry_point` on (P, N) entries.

        Args:
            par: shape (P, 24), the perturbed tables, rad and m.
            out: shape (P, N, 3), filled with the positions, m.
        """
        angles = par.reshape(-1, 4, N_JOINTS)[:, 0::2]  # alpha and theta rows, a view
        ang_cos, ang_sin = np.cos(angles), np.sin(angles)  # (P, 2, 6)
        links = []
        for j in range(N_JOINTS):
            ct, st = ang_cos[:, 1, j, None], ang_sin[:, 1, j, None]
            cqj, sqj = self._cq[j], self._sq[j]
            cos_phi, sin_phi = ct * cqj - st * sqj, st * cqj + ct * sqj
            a, d = par[:, N_JOINTS + j, None], par[:, 3 * N_JOINTS + j, None]
            links.append(
                dh_factors(ang_cos[:, 0, j, None], ang_sin[:, 0, j, None], a, cos_phi, sin_phi, d)
            )
        # (1,)-shaped coordinates: a zero coordinate is computed with, as in C, not skipped.
        tool = self.tool_point_m
        point = carry_point(links, [[tool[0:1]], [tool[1:2]], [tool[2:3]], [1.0]], NUMPY)
        shape = out.shape[:2]
        for k in range(3):
            out[..., k] = np.broadcast_to(point[k][0], shape)


def batched_fk(
    table: DHTable, q: np.ndarray, tool_point_m: np.ndarray | None = None, threads: int = 2
) -> BatchedFK:
    """Shorthand for :class:`BatchedFK` with the automatic backend choice."""
    return BatchedFK(table, q, tool_point_m, threads=threads)
