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
link. That is the same chain as :func:`study.dh.chain`, checked against Pinocchio in
``tests/test_fastfk.py``.

Two backends run the same arithmetic in the same order, so they agree to the rounding of
the sines and cosines of the perturbed α and θ (libm's in C, NumPy's otherwise):

* ``"c"``: a small C kernel, compiled at first use with the system C compiler (``$CC``,
  else ``cc``, ``gcc`` or ``clang``) into a cache directory (``$STUDY_CACHE_DIR``, else
  ``$XDG_CACHE_HOME/study``, else ``~/.cache/study``), keyed by a hash of the source, the
  compiler and its flags, and loaded with :mod:`ctypes` (which releases the GIL during the
  call). A large population is split across ``threads`` POSIX threads by rows (each thread
  gets at least :data:`MIN_POSITIONS_PER_THREAD` positions); each (p, n) is computed by
  the same code whatever the split, so results do not depend on ``threads``.
  Floating-point contraction (FMA) is disabled so that every build rounds the same way.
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

import ctypes
import hashlib
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import threading
import warnings
from pathlib import Path

import numpy as np

from study.errors import ConfigError

from ._dh import N_JOINTS, DHTable

BACKENDS = ("auto", "c", "numpy")
BACKEND_ENV = "STUDY_FASTFK_BACKEND"
CACHE_ENV = "STUDY_CACHE_DIR"
N_PARAMETERS = 4 * N_JOINTS
_ABI_VERSION = 2
# The C backend starts its threads per call: no pool lives between calls, so nothing spins
# between GA generations and a fork is always safe (GNU OpenMP hangs in a forked child).
# A thread start costs 35-50 µs, and on a small VM a sleeping vCPU takes 0.2-0.5 ms to pick
# the new thread up, which is the time of 20 000-60 000 positions; measured on a 2-vCPU VM,
# two threads win only from a few 100 000 positions on. Each thread is therefore given at
# least this many positions, and a smaller batch runs on the calling thread alone. The split
# never changes the results.
MIN_POSITIONS_PER_THREAD = 131072

_C_SOURCE = r"""
/* study.fastfk kernel: tool positions of a modified D-H chain, population x poses. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stddef.h>
#ifndef _WIN32
#include <pthread.h>
#endif

#define FASTFK_ABI_VERSION 2
#define NJ 6
#define NP 24
#define BLOCK 64

int fastfk_abi_version(void) { return FASTFK_ABI_VERSION; }

/* Rows [p0, p1) of the population.
 *   cq, sq:   (6, N) cos and sin of the joint angles, joint-major.
 *   par:      (P, 24) nominal + offsets: alpha[6], a[6], theta[6], d[6] (rad, m).
 *   tool:     (3,) tool point in D-H frame 6, m.
 *   out:      (P, N, 3) positions in D-H frame 0, m.
 * The pose loop is blocked so that it vectorises over poses; each element goes through
 * the same operations in the same order whatever the block or row split. */
#if defined(FASTFK_CLONES)
__attribute__((target_clones("avx2", "default")))
#endif
void fastfk_rows(long p0, long p1, long n_poses, const double *cq, const double *sq,
                 const double *par, const double *tool, double *out)
{
    double x[BLOCK], y[BLOCK], z[BLOCK], c[2 * NJ], s[2 * NJ];
    for (long p = p0; p < p1; ++p) {
        const double *v = par + NP * p;
        double *o = out + 3 * n_poses * p;
        for (int j = 0; j < NJ; ++j) {
            c[j] = cos(v[j]);
            s[j] = sin(v[j]);
            c[NJ + j] = cos(v[2 * NJ + j]);
            s[NJ + j] = sin(v[2 * NJ + j]);
        }
        for (long n0 = 0; n0 < n_poses; n0 += BLOCK) {
            const long m = n_poses - n0 < BLOCK ? n_poses - n0 : BLOCK;
            for (long k = 0; k < m; ++k) {
                x[k] = tool[0];
                y[k] = tool[1];
                z[k] = tool[2];
            }
            for (int j = NJ - 1; j >= 0; --j) {
                const double *cqj = cq + j * n_poses + n0, *sqj = sq + j * n_poses + n0;
                const double ca = c[j], sa = s[j], ct = c[NJ + j], st = s[NJ + j];
                const double a = v[NJ + j], d = v[3 * NJ + j];
                for (long k = 0; k < m; ++k) {
                    const double cp = ct * cqj[k] - st * sqj[k];
                    const double sp = st * cqj[k] + ct * sqj[k];
                    const double zz = z[k] + d;
                    const double xx = cp * x[k] - sp * y[k] + a;
                    const double yy = sp * x[k] + cp * y[k];
                    x[k] = xx;
                    y[k] = ca * yy - sa * zz;
                    z[k] = sa * yy + ca * zz;
                }
            }
            for (long k = 0; k < m; ++k) {
                o[3 * (n0 + k)] = x[k];
                o[3 * (n0 + k) + 1] = y[k];
                o[3 * (n0 + k) + 2] = z[k];
            }
        }
    }
}

typedef struct {
    long p0, p1, n_poses;
    const double *cq, *sq, *par, *tool;
    double *out;
} fastfk_job;

#ifndef _WIN32
static void *fastfk_worker(void *arg)
{
    const fastfk_job *j = (const fastfk_job *)arg;
    fastfk_rows(j->p0, j->p1, j->n_poses, j->cq, j->sq, j->par, j->tool, j->out);
    return NULL;
}
#endif

/* All rows, split into `threads` contiguous row ranges (the first on the calling thread).
 * Returns the number of threads that ran. A thread that cannot be started has its rows
 * computed on the calling thread: same results. */
int fastfk_positions(long n_sets, long n_poses, const double *cq, const double *sq,
                     const double *par, const double *tool, double *out, int threads)
{
#ifdef _WIN32
    threads = 1;
#endif
    if (threads > 64) threads = 64;
    if (threads > n_sets) threads = (int)n_sets;
    if (threads <= 1) {
        fastfk_rows(0, n_sets, n_poses, cq, sq, par, tool, out);
        return 1;
    }
#ifndef _WIN32
    fastfk_job jobs[64];
    pthread_t ids[64];
    int started[64];
    const long chunk = (n_sets + threads - 1) / threads;
    int ran = 1;
    for (int t = 0; t < threads; ++t) {
        long p0 = t * chunk, p1 = p0 + chunk;
        if (p0 > n_sets) p0 = n_sets;
        if (p1 > n_sets) p1 = n_sets;
        fastfk_job job = {p0, p1, n_poses, cq, sq, par, tool, out};
        jobs[t] = job;
        started[t] = 0;
        if (t > 0 && p1 > p0) {
            started[t] = pthread_create(&ids[t], NULL, fastfk_worker, &jobs[t]) == 0;
            ran += started[t];
        }
    }
    fastfk_rows(jobs[0].p0, jobs[0].p1, n_poses, cq, sq, par, tool, out);
    for (int t = 1; t < threads; ++t) {
        if (started[t]) {
            pthread_join(ids[t], NULL);
        } else if (jobs[t].p1 > jobs[t].p0) {
            fastfk_rows(jobs[t].p0, jobs[t].p1, n_poses, cq, sq, par, tool, out);
        }
    }
    return ran;
#endif
}
"""

_BASE_FLAGS = ("-O3", "-ffp-contract=off", "-fPIC", "-shared", "-pthread")
_LIBS = ("-lm",)  # after the source on the command line
# Tried in order: with an AVX2 clone of the kernel chosen at load time, then plain.
_FLAG_SETS = (("-DFASTFK_CLONES",), ())

_lock = threading.Lock()
_default_kernel: _Kernel | None = None
_default_kernel_error: str | None = None
_default_kernel_tried = False
_warned = False


class _Kernel:
    """The loaded shared library and its typed entry point."""

    def __init__(self, path: Path):
        self.path = path
        self.library = ctypes.CDLL(str(path))
        if self.library.fastfk_abi_version() != _ABI_VERSION:
            raise OSError(f"{path}: kernel ABI version mismatch")
        function = self.library.fastfk_positions
        function.restype = ctypes.c_int
        function.argtypes = [ctypes.c_long, ctypes.c_long] + [ctypes.c_void_p] * 5 + [ctypes.c_int]
        self.positions = function


def cache_dir() -> Path:
    """The directory of compiled kernels: ``$STUDY_CACHE_DIR``, else ``~/.cache/study``.

    ``$XDG_CACHE_HOME/study`` is used instead of ``~/.cache/study`` when that variable is set.
    """
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base).expanduser() / "study"


def find_compiler() -> list[str] | None:
    """The C compiler command: ``$CC`` (split like a shell would), else cc, gcc or clang."""
    if os.environ.get("CC"):
        command = shlex.split(os.environ["CC"])
        return command if command and shutil.which(command[0]) else None
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return [path]
    return None


def _compiler_identity(compiler: list[str]) -> str:
    try:
        result = subprocess.run(
            [*compiler, "--version"], capture_output=True, text=True, timeout=60, check=False
        )
    except (OSError, subprocess.SubprocessError) as error:
        raise OSError(f"{compiler[0]} --version failed: {error}") from None
    if result.returncode != 0:
        raise OSError(f"{compiler[0]} --version failed: {result.stderr.strip()[-300:]}")
    return result.stdout.strip().splitlines()[0] if result.stdout.strip() else compiler[0]


def _library_suffix() -> str:
    return {"win32": ".dll", "darwin": ".dylib"}.get(sys.platform, ".so")


def build_kernel(directory: Path | None = None, compiler: list[str] | None = None) -> _Kernel:
    """Compile (or find in the cache) and load the C kernel.

    Args:
        directory: the cache directory (default: :func:`cache_dir`).
        compiler: the compiler command (default: :func:`find_compiler`).

    Returns:
        The loaded kernel.

    Raises:
        OSError: no compiler, the compiler fails on every flag set, or the library does
            not load. The message says why.
    """
    directory = cache_dir() if directory is None else Path(directory)
    compiler = find_compiler() if compiler is None else list(compiler)
    if not compiler:
        raise OSError("no C compiler found (set $CC, or install cc, gcc or clang)")
    identity = _compiler_identity(compiler)
    directory.mkdir(parents=True, exist_ok=True)
    failures = []
    for extra in _FLAG_SETS:
        flags = [*_BASE_FLAGS, *extra]
        key_text = "\0".join(
            [
                _C_SOURCE,
                " ".join(compiler),
                identity,
                *flags,
                *_LIBS,
                platform.machine(),
                sys.platform,
            ]
        )
        key = hashlib.sha256(key_text.encode()).hexdigest()[:20]
        target = directory / f"fastfk-{key}{_library_suffix()}"
        if not target.is_file():
            error = _compile(compiler, flags, directory, target)
            if error:
                failures.append(f"{' '.join(flags)}: {error}")
                continue
        try:
            return _Kernel(target)
        except (OSError, AttributeError) as error:
            failures.append(f"loading {target}: {error}")
    raise OSError(f"the C kernel does not build with {compiler[0]}: " + " | ".join(failures))


def _compile(compiler: list[str], flags: list[str], directory: Path, target: Path) -> str:
    """Compile into a private temporary folder, then move into place atomically.

    Returns:
        An empty string on success, else the end of the compiler's message.
    """
    with tempfile.TemporaryDirectory(dir=directory, prefix=".build-") as build:
        source = Path(build) / "fastfk.c"
        source.write_text(_C_SOURCE, encoding="utf-8")
        output = Path(build) / target.name
        try:
            result = subprocess.run(
                [*compiler, *flags, str(source), "-o", str(output), *_LIBS],
                capture_output=True,
                text=True,
                timeout=300,
                check=False,
            )
        except (OSError, subprocess.SubprocessError) as error:
            return str(error)
        if result.returncode != 0 or not output.is_file():
            return " ".join((result.stderr or result.stdout).split())[-400:] or "failed"
        os.replace(output, target)
    return ""


def default_kernel() -> _Kernel | None:
    """The process-wide C kernel, built on first call; None (and why, kept) if unavailable.

    A cache directory that cannot be written is replaced by a fresh temporary one.
    """
    global _default_kernel, _default_kernel_error, _default_kernel_tried
    with _lock:
        if not _default_kernel_tried:
            _default_kernel_tried = True
            try:
                try:
                    _default_kernel = build_kernel()
                except PermissionError:  # a read-only cache: build in a private temporary one
                    _default_kernel = build_kernel(Path(tempfile.mkdtemp(prefix="study-fastfk-")))
            except OSError as error:
                _default_kernel_error = str(error)
        return _default_kernel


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
                    raise ConfigError(f"BatchedFK: C backend unavailable: {_default_kernel_error}")
                _warn_fallback(_default_kernel_error or "no C kernel")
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
        """The C kernel's recursion on (P, N) arrays, same operations in the same order.

        Args:
            par: shape (P, 24), the perturbed tables, rad and m.
            out: shape (P, N, 3), filled with the positions, m.
        """
        angles = par.reshape(-1, 4, N_JOINTS)[:, 0::2]  # alpha and theta rows, a view
        ang_cos, ang_sin = np.cos(angles), np.sin(angles)  # (P, 2, 6)
        x, y, z = self.tool_point_m
        for j in range(N_JOINTS - 1, -1, -1):
            ca, sa = ang_cos[:, 0, j, None], ang_sin[:, 0, j, None]
            ct, st = ang_cos[:, 1, j, None], ang_sin[:, 1, j, None]
            a, d = par[:, N_JOINTS + j, None], par[:, 3 * N_JOINTS + j, None]
            cqj, sqj = self._cq[j], self._sq[j]
            cp = ct * cqj - st * sqj
            sp = st * cqj + ct * sqj
            zz = z + d
            xx = cp * x - sp * y + a
            yy = sp * x + cp * y
            x = xx
            y = ca * yy - sa * zz
            z = sa * yy + ca * zz
        shape = out.shape[:2]
        out[..., 0] = np.broadcast_to(x, shape)
        out[..., 1] = np.broadcast_to(y, shape)
        out[..., 2] = np.broadcast_to(z, shape)


def batched_fk(
    table: DHTable, q: np.ndarray, tool_point_m: np.ndarray | None = None, threads: int = 2
) -> BatchedFK:
    """Shorthand for :class:`BatchedFK` with the automatic backend choice."""
    return BatchedFK(table, q, tool_point_m, threads=threads)
