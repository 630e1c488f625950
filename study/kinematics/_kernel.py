"""The C kernel of :class:`study.kinematics.BatchedFK`: its source, compiler and cache.

The kernel is compiled at first use with the system C compiler (``$CC``, else ``cc``,
``gcc`` or ``clang``) into a cache directory (``$STUDY_CACHE_DIR``, else
``$XDG_CACHE_HOME/study``, else ``~/.cache/study``), keyed by a hash of the source, the
compiler and its flags, and loaded with :mod:`ctypes` (which releases the GIL during the
call). Floating-point contraction (FMA) is disabled so that every build rounds the same
way. The arithmetic is that of :func:`study.kinematics.chain` applied to the tool point,
from D-H frame 6 back to frame 0; ``tests/test_fastfk.py`` checks it against the chain
and Pinocchio.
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
from pathlib import Path

CACHE_ENV = "STUDY_CACHE_DIR"
_ABI_VERSION = 2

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
_default_kernel: Kernel | None = None
_default_kernel_error: str | None = None
_default_kernel_tried = False


class Kernel:
    """The loaded shared library and its typed entry point ``positions``.

    Args:
        path: the compiled library.

    Attributes:
        path: the library loaded.
        positions: ``fastfk_positions(n_sets, n_poses, cq, sq, par, tool, out, threads)``.
    """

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


def build_kernel(directory: Path | None = None, compiler: list[str] | None = None) -> Kernel:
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
            return Kernel(target)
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


def default_kernel_error() -> str | None:
    """Why :func:`default_kernel` gave None (None if it has not, or has not been tried)."""
    return _default_kernel_error


def default_kernel() -> Kernel | None:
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
