"""Measurement files: a strict reader and a deterministic writer of the project's CSV format.

A measurement file has a header row, then one row per measured pose::

    q1,q2,q3,q4,q5,q6,x,y,z[,qw,qx,qy,qz][,payload_kg]

``q1..q6`` are joint angles in rad, ``x,y,z`` the measured tool point in m (in the robot's
base frame, or in a measurement-device frame), the optional ``qw,qx,qy,qz`` the measured
tool orientation as a unit quaternion, and the optional ``payload_kg`` the mass at the tool
when the pose was measured (>= 0 kg, in every row or none; without the column, 0). A UTF-8 byte-order mark and CRLF line endings are
accepted; blank lines are skipped (line numbers still count them).

Files from elsewhere are read through a column :class:`Mapping` (a TOML file, a dict, or a
``"x=x1,y=y1,...,unit=mm"`` string): it names the file's columns, declares the position unit
(m or mm, never guessed) and the orientation columns (quaternion, roll-pitch-yaw or rotation
vector). Every refusal is a :class:`~study.errors.MeasurementError` whose one-line message
names the file, the line (header = line 1) and the column or key, what was found and what was
expected. See ``docs/measurements.md``.

Example:
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from study import load_robot
    >>> from study.measurements import Measurements, read_measurements
    >>> from study.export import write_measurements
    >>> q = np.array([[0.0, -1.0, 1.0, 0.0, 1.5, 0.0], [0.5, -1.2, 1.1, 0.1, 1.4, 0.2]])
    >>> p = np.array([[0.5, 0.1, 0.3], [0.4, 0.3, 0.25]])
    >>> path = Path(tempfile.mkdtemp()) / "poses.csv"
    >>> write_measurements(path, Measurements.from_arrays(q, p))
    >>> print(path.read_text(), end="")
    q1,q2,q3,q4,q5,q6,x,y,z
    0.0,-1.0,1.0,0.0,1.5,0.0,0.5,0.1,0.3
    0.5,-1.2,1.1,0.1,1.4,0.2,0.4,0.3,0.25
    >>> m = read_measurements(path, robot=load_robot("ur5"))
    >>> len(m), m.rows.tolist(), m.positions_m.shape, m.quaternions is None
    (2, [2, 3], (2, 3), True)
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from study.errors import MeasurementError
from study.validation import did_you_mean

if TYPE_CHECKING:
    from study.kinematics import Robot

from ._checks import _check_quaternions, _joint_limit_check, _position_check
from ._container import Measurements, _find_duplicates
from ._mapping import (
    COLUMN_KEYS,
    IGNORE_ALL,
    JOINT_KEYS,
    ORIENTATION_COLUMNS,
    PAYLOAD_KEY,
    POSITION_KEYS,
    QUATERNION_KEYS,
    ROTVEC_KEYS,
    RPY_CONVENTIONS,
    RPY_KEYS,
    Mapping,
    joint_keys,
    read_mapping,
)
from ._tokens import (
    _Column,
    _is_number,
    _lines,
    _listing,
    _number,
    _plain_numbers,
    _read_text,
    _short,
)

FRAMES = ("base", "device")


def _expected_header() -> str:
    return ",".join(JOINT_KEYS + POSITION_KEYS) + "[," + ",".join(QUATERNION_KEYS) + "]"


def _check_header(header: list[str], line: int, where: str) -> None:
    if all(_is_number(cell) for cell in header):
        raise MeasurementError(
            f"{where}: line {line}: found numbers ({_short(','.join(header))}) where the header "
            f"row should be; expected a header naming the columns, e.g. {_expected_header()}"
        )
    seen: dict[str, int] = {}
    for i, name in enumerate(header, start=1):
        if not name:
            raise MeasurementError(
                f"{where}: line {line}, column {i}: empty column name; expected a name for "
                "every column (a trailing comma?)"
            )
        if name in seen:
            raise MeasurementError(
                f"{where}: line {line}: column {name!r} appears twice (columns {seen[name]} "
                f"and {i}); expected each column once"
            )
        seen[name] = i


def _separator_hint(header: list[str]) -> str:
    if len(header) == 1:
        for sep, label in ((";", "';'"), ("\t", "tab")):
            if sep in header[0]:
                return f"; the file looks {label}-separated, expected ','"
    return ""


def _find_column(
    key: str,
    header: list[str],
    index: dict[str, int],
    mapping: Mapping,
    robot,
    line: int,
    where: str,
) -> _Column:
    name = mapping.column(key)
    joint = key[0] == "q" and key[1:].isdigit()
    if joint and key not in mapping.columns and name not in index and robot is not None:
        urdf_name = robot.joint_names[int(key[1:]) - 1]
        if urdf_name in index:
            name = urdf_name
    if name in index:
        return _Column(key, name, index[name])
    origin = f" for {key} (mapping {mapping.source})" if name != key else ""
    taken = {mapping.column(k) for k in COLUMN_KEYS}
    hint = did_you_mean(name, [h for h in header if h not in taken])
    raise MeasurementError(
        f"{where}: line {line}: missing column {name!r}{origin}{hint}; "
        f"found columns {_listing(header)}{_separator_hint(header)}; "
        f"expected {_expected_header()}, or a column mapping"
    )


def _layout(header: list[str], line: int, mapping: Mapping, robot, where: str):
    """The used columns: joints (6), positions (3), orientation (0, 3 or 4), its kind, payload."""
    index = {name: i for i, name in enumerate(header)}

    def find(keys):
        return [_find_column(k, header, index, mapping, robot, line, where) for k in keys]

    n_joints = getattr(robot, "n_joints", len(JOINT_KEYS))  # a SerialRobot: any number
    joints, positions = find(joint_keys(n_joints)), find(POSITION_KEYS)
    kind = mapping.orientation
    if kind == "auto":
        present = [k for k in QUATERNION_KEYS if mapping.column(k) in index]
        kind = "quaternion" if present else "none"
    orientation = [] if kind == "none" else find(ORIENTATION_COLUMNS[kind])
    payload = find((PAYLOAD_KEY,)) if mapping.column(PAYLOAD_KEY) in index else []
    used: dict[int, str] = {}
    for c in joints + positions + orientation + payload:
        if c.index in used:
            raise MeasurementError(
                f"{where}: line {line}, column {c.index + 1}: column {c.name!r} would be read "
                f"for both {used[c.index]} and {c.key} (mapping {mapping.source}); expected "
                "one column per key"
            )
        used[c.index] = c.key
    if IGNORE_ALL not in mapping.ignore:
        ignored = set(mapping.ignore)
        for i, name in enumerate(header):
            if i not in used and name not in ignored:
                raise MeasurementError(
                    f"{where}: line {line}, column {i + 1}: unknown column {name!r}"
                    f"{did_you_mean(name, COLUMN_KEYS)}; expected {_expected_header()}; "
                    "to skip it, list it under 'ignore' in a column mapping"
                )
    return joints, positions, orientation, kind, (payload[0] if payload else None)


def _units(kind: str, mapping: Mapping) -> dict[str, str]:
    units = dict.fromkeys(joint_keys(99), "rad") | dict.fromkeys(POSITION_KEYS, mapping.unit)
    units |= dict.fromkeys(QUATERNION_KEYS, "") | {PAYLOAD_KEY: "kg"}
    return units | dict.fromkeys(RPY_KEYS + ROTVEC_KEYS, "rad")


def _parse_rows(rows_iter, width: int, columns: list[_Column], units: dict, where: str):
    """Shape (N, len(columns)) values and (N,) line numbers of the data rows."""
    cells, lines = [], []
    for number, fields in rows_iter:
        if len(fields) != width:
            hint = _separator_hint(fields) if width > 1 else ""
            raise MeasurementError(
                f"{where}: line {number}: found {len(fields)} fields; expected {width} "
                f"(one per header column){hint}"
            )
        cells.append([fields[c.index] for c in columns])
        lines.append(number)
    values = _plain_numbers(cells)
    if values is None:  # something to report: find the first bad cell, row by row
        values = [
            [
                _number(cell, number, c, where, units[c.key])
                for cell, c in zip(row, columns, strict=True)
            ]
            for row, number in zip(cells, lines, strict=True)
        ]
    return np.array(values, dtype=float).reshape(len(lines), len(columns)), np.array(
        lines, dtype=np.int64
    )


def _check_payload_cells(rows: list, payload: _Column | None, where: str) -> list:
    """The rows, after checking that the payload column is filled in every row or in none."""
    if payload is None:
        return rows
    empty = [
        number
        for number, fields in rows
        if payload.index < len(fields) and not fields[payload.index]
    ]
    if empty and len(empty) < len(rows):
        raise MeasurementError(
            f"{where}: line {empty[0]}, {payload.label()}: empty, while other rows give a "
            f"payload; expected {PAYLOAD_KEY} in every row (0 for none) or the column left out"
        )
    if empty:  # an empty column: no payload anywhere
        for _, fields in rows:
            fields[payload.index] = "0"
    return rows


def _to_quaternions(kind: str, values: np.ndarray, mapping: Mapping) -> np.ndarray:
    """Shape (N, 4) unit quaternions (w, x, y, z), w >= 0, from RPY or rotation vectors."""
    if len(values) == 0:
        return np.zeros((0, 4))
    from scipy.spatial.transform import Rotation  # here: importing SciPy costs 0.1-0.3 s

    if kind == "rpy":
        rotation = Rotation.from_euler(RPY_CONVENTIONS[mapping.rpy_convention], values)
    else:
        rotation = Rotation.from_rotvec(values)
    xyzw = np.atleast_2d(rotation.as_quat()).reshape(len(values), 4)
    wxyz = xyzw[:, [3, 0, 1, 2]]
    return np.where(wxyz[:, :1] < 0.0, -wxyz, wxyz)


def _orientations(
    kind: str, values: np.ndarray, rows: np.ndarray, orientation: list, mapping: Mapping, where: str
):
    """Shape (N, 4) quaternions (w, x, y, z) from the orientation columns, or None.

    ``values`` holds the columns after the joints and the position, orientation first.
    """
    if kind == "quaternion":
        quats = values[:, :4]
        _check_quaternions(quats, rows, orientation, where)
        return quats
    if kind in ("rpy", "rotvec"):
        return _to_quaternions(kind, values[:, :3], mapping)
    return None


def read_measurements(
    path: str | os.PathLike,
    *,
    mapping: Mapping | dict | str | os.PathLike | None = None,
    robot: Robot | None = None,
    frame: str = "base",
) -> Measurements:
    """Read and validate a measurement CSV file.

    Args:
        path: the file (str or Path); messages name it as given.
        mapping: None (the project's column names, m), or anything :func:`read_mapping`
            takes: a :class:`Mapping`, dict, TOML path, ready-mapping name or
            ``"key=value,..."`` string.
        robot: a :class:`study.kinematics.Robot`, or None. When given: joint angles are checked
            against its URDF limits, points against its reach, and joint columns may be
            named after its URDF joints (``shoulder_pan_joint``...) without a mapping.
        frame: ``"base"`` (points in the robot's base frame: each must lie within
            ``REACH_FACTOR`` x reach + ``REACH_MARGIN_M`` of the origin) or ``"device"`` (a
            tracker's frame: only the spread of the points is checked).

    Returns:
        The measurements: positions in m, orientations (if any) as (w, x, y, z) quaternions.

    Raises:
        MeasurementError: one line naming the file, the line and column, what was found
            and what was expected (see ``docs/measurements.md``).
    """
    where = str(path)
    if frame not in FRAMES:
        raise MeasurementError(
            f"{where}: frame {_short(frame)}{did_you_mean(str(frame), FRAMES)}; "
            f"expected one of {', '.join(repr(f) for f in FRAMES)}"
        )
    mapping = Mapping() if mapping is None else read_mapping(mapping)
    text = _read_text(Path(path), "a measurement CSV file")
    lines = _lines(text, where)
    first = next(lines, None)
    if first is None:
        raise MeasurementError(
            f"{where}: line 1: the file is empty; expected a header row {_expected_header()} "
            "and one row per measurement"
        )
    header_line, header = first
    _check_header(header, header_line, where)
    joints, positions, orientation, kind, payload = _layout(
        header, header_line, mapping, robot, where
    )
    columns = joints + positions + orientation + ([payload] if payload else [])
    data = _check_payload_cells(list(lines), payload, where)
    values, rows = _parse_rows(data, len(header), columns, _units(kind, mapping), where)
    nq = len(joints)
    q, p = values[:, :nq], values[:, nq : nq + 3] * mapping.scale_to_m
    mass = values[:, -1] if payload else None
    quats = _orientations(kind, values[:, nq + 3 :], rows, orientation, mapping, where)
    if robot is not None:
        _joint_limit_check(q, rows, joints, robot, where)
        _position_check(p, rows, robot, frame, mapping, where)
    return Measurements(q, p, quats, rows, where, _find_duplicates(q, rows), mass)
