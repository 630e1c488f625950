"""Outputs that appear whole or not at all, and bytes that depend only on the seed.

Everything is written into a temporary folder next to the target and renamed into
place at the end; a failure or Ctrl-C removes the temporary folder. An existing
target is not replaced without ``force``.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from study.errors import OutputError

_interrupt = {"requested": False}


def note_interrupt(signum=None, frame=None) -> None:
    """A SIGINT handler: remember the Ctrl-C, then raise KeyboardInterrupt.

    A library may swallow the KeyboardInterrupt (CasADi's Python callbacks do); the
    remembered request still stops every output from being renamed into place.
    """
    _interrupt["requested"] = True
    raise KeyboardInterrupt


def interrupt_requested() -> bool:
    return _interrupt["requested"]


def reset_interrupt() -> None:
    _interrupt["requested"] = False


def _commit_point() -> None:
    if _interrupt["requested"]:
        raise KeyboardInterrupt


def _temporary_sibling(target: Path) -> Path:
    return target.parent / f".{target.name}.partial-{os.getpid()}"


def _refuse_existing(target: Path, force: bool) -> None:
    if target.exists() and not force:
        raise OutputError(f"{target}: exists already; pass --force to replace it")


def _attempt(action, target: Path, what: str):
    """Run ``action()``; an OS refusal becomes a one-line :class:`OutputError` about ``target``."""
    try:
        return action()
    except OSError as error:
        reason = error.strerror or type(error).__name__
        where = (
            f" ({error.filename})" if error.filename and str(error.filename) != str(target) else ""
        )
        raise OutputError(
            f"{target}: {what}: {reason}{where}; expected a writable output path"
        ) from None


def _make_parents(target: Path) -> list[Path]:
    """Make the folders above ``target`` that are missing; return them, deepest first."""
    missing = [p for p in target.parents if not p.exists()]
    above = target.parents[len(missing)] if len(missing) < len(target.parents) else Path(".")
    if not above.is_dir():
        raise OutputError(
            f"{target}: {above} is not a folder; expected an output path inside a folder"
        )
    for folder in reversed(missing):
        _attempt(lambda f=folder: f.mkdir(exist_ok=True), target, "cannot make its folder")
    return missing


def _remove_empty(folders: list[Path]) -> None:
    """Remove folders this run made (deepest first), if they are still empty."""
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:
            return


@contextmanager
def output_folder(target: Path | str, force: bool = False):
    """Yield a temporary folder; on success it replaces ``target`` in one rename."""
    target = Path(target)
    _refuse_existing(target, force)
    created = _make_parents(target)
    temporary = _temporary_sibling(target)
    try:
        shutil.rmtree(temporary, ignore_errors=True)
        _attempt(temporary.mkdir, target, "cannot make a temporary folder next to it")
        yield temporary
        _commit_point()
        if target.exists():
            old = target.parent / f".{target.name}.old-{os.getpid()}"
            os.replace(target, old)
            os.replace(temporary, target)
            shutil.rmtree(old, ignore_errors=True) if old.is_dir() else old.unlink()
        else:
            os.replace(temporary, target)
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        _remove_empty(created)
        raise


@contextmanager
def output_file(target: Path | str, force: bool = False):
    """Yield a temporary file path; on success it replaces ``target``."""
    target = Path(target)
    _refuse_existing(target, force)
    if target.is_dir():
        raise OutputError(f"{target}: is a folder; expected a file path")
    created = _make_parents(target)
    temporary = _temporary_sibling(target)
    try:
        yield temporary
        _commit_point()
        os.replace(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        _remove_empty(created)
        raise


def clean(value):
    """A JSON-ready copy: NumPy to Python, NaN/inf to None, tuples to lists."""
    if isinstance(value, dict):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return clean(value.tolist())
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, Path):
        return str(value)
    return value


def write_json(path: Path, data) -> None:
    """Deterministic JSON (key order as given, floats as repr)."""
    path.write_text(json.dumps(clean(data), indent=2, allow_nan=False) + "\n", encoding="utf-8")
