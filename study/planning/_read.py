r"""Reading a plan back: ``plan.csv``'s joint angles, strictly.

The header must be exactly ``q1,q2,q3,q4,q5,q6`` and every row six finite numbers (rad);
anything else is one :class:`study.errors.MeasurementError` naming the file and the line.

Example:
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "plan.csv"
    >>> _ = path.write_text("q1,q2,q3,q4,q5,q6\n0,-1.5,0,-1.5,0,0\n")
    >>> read_plan(path).tolist()
    [[0.0, -1.5, 0.0, -1.5, 0.0, 0.0]]
    >>> _ = path.write_text("q1,q2,q3,q4,q5,q6\n0,-1.5,0,-1.5,0\n")
    >>> read_plan(path)
    Traceback (most recent call last):
    ...
    study.errors.MeasurementError: ...plan.csv line 2: expected 6 joint angles (rad), found 5 values
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from study.errors import MeasurementError
from study.measurements._tokens import _read_text as read_text  # missing, binary, BOM

HEADER = ",".join(f"q{j}" for j in range(1, 7))


def read_plan(path: Path | str) -> np.ndarray:
    """The poses of a ``plan.csv``: shape (N, 6), rad, N >= 1, in the file's order.

    Raises:
        MeasurementError: the file is missing, not UTF-8 text (a byte-order mark is
            dropped, as the measurement reader drops it), has another header, or a row
            that is not six finite numbers (the message names the file and line).
    """
    path = Path(path)
    lines = read_text(path, "a plan.csv (q1..q6, rad)").splitlines()
    if not lines or lines[0].strip() != HEADER:
        found = lines[0][:60] if lines else "an empty file"
        raise MeasurementError(f"{path} line 1: expected the header {HEADER}, found {found!r}")
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cells = line.split(",")
        if len(cells) != 6:
            raise MeasurementError(
                f"{path} line {number}: expected 6 joint angles (rad), found {len(cells)} values"
            )
        try:
            values = [float(c) for c in cells]
        except ValueError:
            raise MeasurementError(
                f"{path} line {number}: expected 6 numbers (rad), found {line[:60]!r}"
            ) from None
        if not all(math.isfinite(v) for v in values):
            raise MeasurementError(f"{path} line {number}: joint angles must be finite")
        rows.append(values)
    if not rows:
        raise MeasurementError(f"{path}: no poses after the header")
    return np.array(rows, dtype=float)
