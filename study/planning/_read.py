r"""Reading a plan back: ``plan.csv``'s joint angles, strictly.

The header must be exactly ``q1,...,qn`` for the robot's n joints (``q1,q2,q3,q4,q5,q6``
for a 6R arm, ``q1,...,q8`` for the TIAGo) and every row n finite numbers (rad, m for a
prismatic joint); anything else is one :class:`study.errors.MeasurementError` naming the
file and the line.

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


def plan_header(n_joints: int = 6) -> str:
    """The header of a plan of ``n_joints`` joints: ``q1,...,qn``."""
    return ",".join(f"q{j}" for j in range(1, n_joints + 1))


def read_plan(path: Path | str, n_joints: int = 6) -> np.ndarray:
    """The poses of a ``plan.csv``: shape (N, n_joints), rad, N >= 1, in the file's order.

    Args:
        path: the file.
        n_joints: the robot's joint count n: the header must be ``q1,...,qn``.

    Raises:
        MeasurementError: the file is missing, not UTF-8 text (a byte-order mark is
            dropped, as the measurement reader drops it), has another header (another
            joint count among them), or a row that is not n finite numbers (the message
            names the file and line).
    """
    path = Path(path)
    header = plan_header(n_joints)
    lines = read_text(path, f"a plan.csv (q1..q{n_joints}, rad)").splitlines()
    if not lines or lines[0].strip() != header:
        found = lines[0][:60] if lines else "an empty file"
        raise MeasurementError(
            f"{path} line 1: expected the header {header} (the robot's {n_joints} joints), "
            f"found {found!r}"
        )
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cells = line.split(",")
        if len(cells) != n_joints:
            raise MeasurementError(
                f"{path} line {number}: expected {n_joints} joint angles (rad), "
                f"found {len(cells)} values"
            )
        try:
            values = [float(c) for c in cells]
        except ValueError:
            raise MeasurementError(
                f"{path} line {number}: expected {n_joints} numbers (rad), found {line[:60]!r}"
            ) from None
        bad = next((j for j, v in enumerate(values) if not math.isfinite(v)), None)
        if bad is not None:
            raise MeasurementError(
                f"{path} line {number}, column 'q{bad + 1}': found {cells[bad].strip()!r}; "
                "expected a finite joint angle (rad)"
            )
        rows.append(values)
    if not rows:
        raise MeasurementError(f"{path}: no poses after the header")
    return np.array(rows, dtype=float)
