"""A calibration's figures drawn by a second process while the first one fits.

Importing matplotlib takes some 0.4 s and drawing the four figures of a calibration
folder as long again: on a machine with two cores, a process forked before the fit
imports matplotlib while the fit runs, then draws what it is sent
(:func:`~._study.calibration_figure_data`: arrays and numbers only) with the same code
as :func:`~._study.calibration_figures`, so the files are the same bytes either way.

The parent waits for every figure before it goes on (``report.html`` embeds them), and
the output folder's atomic rename comes after that. Leaving the ``with`` block, on
success, error or Ctrl-C, stops the child and waits for it, so that nothing writes into
a folder that is being removed. Without ``fork`` (Windows, macOS' default) or with a
single core, the figures are drawn in the process itself.

Example:
    >>> with FigureProcess(background=False) as drawer:
    ...     drawer.background
    False
"""

from __future__ import annotations

import contextlib
import os
import signal
from pathlib import Path
from typing import Any

from ._study import calibration_figure_data, draw_calibration_figures


def _background_possible() -> bool:
    """Whether a forked second process can draw on a core of its own."""
    import multiprocessing

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return "fork" in multiprocessing.get_all_start_methods() and (cores or 1) >= 2


def _serve(connection: Any) -> None:
    """The child: import matplotlib now, then draw each ``(folder, data)`` it receives."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    import matplotlib.backends.backend_agg  # noqa: F401  (the 0.4 s, while the parent fits)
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
            draw_calibration_figures(Path(folder), data)
        except BaseException as error:  # noqa: BLE001 (sent back, raised by the parent)
            connection.send(error)
        else:
            connection.send(None)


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

    def __enter__(self) -> FigureProcess:
        if self.background:
            import multiprocessing

            context = multiprocessing.get_context("fork")
            self._connection, child = context.Pipe()
            self._process = context.Process(target=_serve, args=(child,), daemon=True)
            self._process.start()
            child.close()
        return self

    def __exit__(self, kind: object, *exc_info: object) -> None:
        if self._process is None:
            return
        if kind is None:  # done: let it leave; on an error, stop it at once
            with contextlib.suppress(OSError):  # the child may have gone already
                self._connection.send(None)
            self._process.join(timeout=5.0)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()
        self._connection.close()
        self._process = None

    def calibration_figures(self, folder: Path, result: Any, measurements: Any) -> None:
        """:func:`study.viz.calibration_figures`, drawn by the second process if there is one.

        Returns once every figure is written; an error in the drawing is raised here.
        """
        data = calibration_figure_data(result, measurements)
        if self._process is None:
            draw_calibration_figures(folder, data)
            return
        self._connection.send((str(folder), data))
        try:
            error = self._connection.recv()
        except EOFError as gone:
            raise RuntimeError(
                "the process drawing the figures ended without drawing them"
            ) from gone
        if error is not None:
            raise error
