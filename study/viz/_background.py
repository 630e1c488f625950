"""A calibration's figures drawn by a second process while the first one fits.

Importing matplotlib takes some 0.4 s and drawing the four figures of a calibration
folder as long again: on a machine with two cores, a process forked before the fit
imports matplotlib while the fit runs, then draws what it is sent
(:func:`~._study.calibration_figure_data`: arrays and numbers only) with the same code
as :func:`~._study.calibration_figures`, so the files are the same bytes either way. It
forks once more to draw them (two figures in each process, on two cores).

The parent sends the figures' data as soon as the fit is done
(:meth:`FigureProcess.submit`), goes on (cross-validation, the other files) and waits for
every figure before the pages (``report.html`` embeds them); the output folder's atomic
rename comes after that. An error or Ctrl-C kills the drawing processes, one process
group, and waits for them (:meth:`FigureProcess.stopped_on_error` inside the output
folder's block), so that nothing writes into a folder being removed. Without ``fork``
(Windows, macOS' default) or with a single core, the figures are drawn in the process
itself.

Example:
    >>> with FigureProcess(background=False) as drawer:
    ...     drawer.background
    False
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ._study import FIGURE_NAMES, calibration_figure_data, draw_calibration_figures


def _background_possible() -> bool:
    """Whether a forked second process can draw on a core of its own."""
    import multiprocessing

    cores = len(os.sched_getaffinity(0)) if sys.platform == "linux" else os.cpu_count()
    return "fork" in multiprocessing.get_all_start_methods() and (cores or 1) >= 2


def _draw_in_two(folder: Path, data: dict, helper: Any) -> None:
    """Half the figures here, half in a process forked from this one, matplotlib loaded.

    The fork costs a few milliseconds; on two cores the two halves take half the time.
    An error in either half is raised here once both have ended. ``helper.value`` holds
    the second half's pid while it runs (for :func:`_kill_group`).
    """
    import pickle

    half = len(FIGURE_NAMES) // 2
    read, write = os.pipe()
    try:
        pid = os.fork()
    except OSError:  # no process to spare: all of them here
        os.close(read)
        os.close(write)
        draw_calibration_figures(folder, data)
        return
    if pid == 0:  # the second half, then leave at once (nothing of this process' exit)
        os.close(read)
        status = 0
        try:
            draw_calibration_figures(folder, data, FIGURE_NAMES[half:])
        except BaseException as error:  # noqa: BLE001 (sent to the first half)
            status = 1
            with contextlib.suppress(Exception), os.fdopen(write, "wb") as out:
                pickle.dump(error, out)
        os._exit(status)
    os.close(write)
    helper.value = pid
    try:
        draw_calibration_figures(folder, data, FIGURE_NAMES[:half])
    finally:
        with os.fdopen(read, "rb") as message:
            sent = message.read()
        _, status = os.waitpid(pid, 0)
        helper.value = 0
    if status != 0:
        raise pickle.loads(sent) if sent else RuntimeError("drawing the figures failed")


def _serve(connection: Any, helper: Any) -> None:
    """The child: import matplotlib now, then draw each ``(folder, data)`` it receives."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    os.setpgid(0, 0)  # a group of its own, with the half it forks: stopped together
    # the 0.4 s, while the parent fits (drawing a small figure here too saves nothing:
    # measured, the first figures cost the same after it)
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401

    while True:
        try:
            job = connection.recv()
        except EOFError:
            return
        if job is None:
            return
        folder, data = job
        try:
            _draw_in_two(Path(folder), data, helper)
        except BaseException as error:  # noqa: BLE001 (sent back, raised by the parent)
            connection.send(error)
        else:
            connection.send(None)


def _gone(pid: int) -> bool:
    """Whether process ``pid`` has ended (a zombie that nobody reaps counts as ended)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
    except (OSError, IndexError):
        return True


def _kill_group(process: Any, helper: int, wait_s: float = 1.0) -> None:
    """SIGKILL ``process``, its group and so the half it forked (``helper``, 0: none); wait.

    The forked half, orphaned, may stay a zombie (this machine's PID 1 need not reap):
    it has ended all the same, and writes nothing more.
    """
    import time

    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(process.pid, signal.SIGKILL)
    process.kill()  # if it had no group of its own yet
    process.join()
    deadline = time.monotonic() + wait_s
    while helper and not _gone(helper) and time.monotonic() < deadline:
        time.sleep(0.005)


class FigureProcess:
    """Draws calibration figures in a forked process (a context manager).

    Args:
        background: fork a process to draw (None: when ``fork`` and two cores exist).

    Attributes:
        background: whether the figures are drawn by a second process.
    """

    def __init__(self, background: bool | None = None) -> None:
        self.background = _background_possible() if background is None else background
        self._process: Any = None
        self._connection: Any = None
        self._pending: str | None = None  # the folder whose figures are being drawn
        self._helper: Any = None

    def __enter__(self) -> FigureProcess:
        if self.background:
            import multiprocessing

            context = multiprocessing.get_context("fork")
            for stream in (sys.stdout, sys.stderr):  # nothing buffered is written twice
                stream.flush()
            self._connection, child = context.Pipe()
            self._helper = context.Value("i", 0, lock=False)  # the pid of the half it forks
            self._process = context.Process(target=_serve, args=(child, self._helper), daemon=True)
            self._process.start()
            child.close()
            with contextlib.suppress(OSError):  # its own group (it says so too, see _serve)
                os.setpgid(self._process.pid, self._process.pid)
        return self

    def __exit__(self, kind: object, *exc_info: object) -> None:
        self.stop(kill=kind is not None)

    def stop(self, kill: bool = False) -> None:
        """Stop the second process and wait for it: at once with ``kill``, else once idle."""
        if self._process is None:
            return
        if not kill:
            with contextlib.suppress(OSError):  # the child may have gone already
                self._connection.send(None)
            self._process.join(timeout=5.0)
        if self._process.is_alive():
            _kill_group(self._process, self._helper.value)
        self._connection.close()
        self._process = None

    @contextlib.contextmanager
    def stopped_on_error(self) -> Iterator[None]:
        """Kill the second process if the block raises (before an enclosing cleanup runs).

        Enter it inside :func:`study.export.output_folder`, so that nothing writes into
        the temporary folder while it is being removed.
        """
        try:
            yield
        except BaseException:
            self.stop(kill=True)
            raise

    def submit(self, folder: Path, result: Any, measurements: Any) -> None:
        """Start drawing ``folder``'s figures in the second process and return at once.

        The figures show ``result`` as it is now (its arrays are sent now). Without a
        second process this does nothing: :meth:`calibration_figures` draws them.
        """
        if self._process is None:
            return
        self._connection.send((str(folder), calibration_figure_data(result, measurements)))
        self._pending = str(folder)

    def calibration_figures(self, folder: Path, result: Any, measurements: Any) -> None:
        """:func:`study.viz.calibration_figures`, drawn by the second process if there is one.

        Waits for the drawing that :meth:`submit` started for ``folder`` (or starts one
        now). Returns once every figure is written; an error in the drawing is raised here.
        """
        if self._process is None:
            draw_calibration_figures(folder, calibration_figure_data(result, measurements))
            return
        if self._pending != str(folder):
            self.submit(folder, result, measurements)
        self._pending = None
        try:
            error = self._connection.recv()
        except EOFError as gone:
            raise RuntimeError(
                "the process drawing the figures ended without drawing them"
            ) from gone
        if error is not None:
            raise error
