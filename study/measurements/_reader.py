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

from ._checks import (
    _check_quaternions,
    _check_stds,
    _joint_limit_check,
    _position_check,
    _revolute,
)
from ._container import Measurements, _find_duplicates
from ._layout import (
    _check_header,
    _expected_header,
    _Layout,
    _layout,
    _raw_data_line,
    _separator_hint,
)
from ._mapping import (
    PAYLOAD_KEY,
    POSITION_KEYS,
    QUATERNION_KEYS,
    ROTVEC_KEYS,
    RPY_CONVENTIONS,
    RPY_KEYS,
    STD_KEYS,
    TEMPERATURE_KEY,
    TIME_KEY,
    Mapping,
    joint_keys,
)
from ._mapping_read import read_mapping
from ._tokens import _Column, _lines, _number, _plain_numbers, _read_text, _short

FRAMES = ("base", "device")


def _units(mapping: Mapping) -> dict[str, str]:
    """The unit each key's cells are in, for messages."""
    units = dict.fromkeys(joint_keys(99), mapping.angle_unit)
    units |= dict.fromkeys(POSITION_KEYS + STD_KEYS, mapping.unit)
    units |= dict.fromkeys(QUATERNION_KEYS, "") | {PAYLOAD_KEY: "kg"}
    units |= {TEMPERATURE_KEY: "deg C", TIME_KEY: "s"}
    return units | dict.fromkeys(RPY_KEYS + ROTVEC_KEYS, "rad")


def _parse_rows(rows_iter, width: int, columns: list[_Column], mapping: Mapping, where: str):
    """Shape (N, len(columns)) values and (N,) line numbers of the data rows."""
    cells, lines = [], []
    units = _units(mapping)
    for number, fields in rows_iter:
        if len(fields) != width:
            hint = _separator_hint(fields, mapping) if width > 1 else ""
            raise MeasurementError(
                f"{where}: line {number}: found {len(fields)} fields; expected {width} "
                f"(one per header column){hint}"
            )
        cells.append([fields[c.index] for c in columns])
        lines.append(number)
    values = _plain_numbers(cells, mapping.decimal)
    if values is None:  # something to report: find the first bad cell, row by row
        values = np.array(
            [
                [
                    _number(cell, number, c, where, units[c.key], mapping.decimal)
                    for cell, c in zip(row, columns, strict=True)
                ]
                for row, number in zip(cells, lines, strict=True)
            ],
            dtype=float,
        )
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
    lines = _lines(text, where, mapping.delimiter)
    first = next(lines, None)
    if first is None:
        raise MeasurementError(
            f"{where}: line 1: the file is empty; expected a header row {_expected_header()} "
            "and one row per measurement"
        )
    header_line, header = first
    _check_header(header, header_line, where)
    sample = _raw_data_line(text) if len(header) == 1 else ""
    layout = _layout(header, header_line, mapping, robot, where, sample)
    data = _check_payload_cells(list(lines), layout.payload, where)
    values, rows = _parse_rows(data, len(header), layout.columns(), mapping, where)
    return _assemble(values, rows, layout, mapping, robot, frame, where)


def _assemble(
    values: np.ndarray,
    rows: np.ndarray,
    layout: _Layout,
    mapping: Mapping,
    robot,
    frame: str,
    where: str,
) -> Measurements:
    """The measurements from the parsed values (N, columns), in SI units, checked."""
    parts = _Parts(values)
    q = _joint_angles(parts.take(len(layout.joints)), mapping, robot)
    p = parts.point(layout) * mapping.scale_to_m
    quats = _orientations(
        layout.kind, parts.take(len(layout.orientation)), rows, layout.orientation, mapping, where
    )
    std = parts.take(len(layout.stds))
    if layout.stds:
        _check_stds(std, rows, layout.stds, mapping.unit, where)
    optional = [
        parts.take(1)[:, 0] if c is not None else None
        for c in (layout.payload, layout.temperature, layout.time)
    ]
    if robot is not None:
        _joint_limit_check(q, rows, layout.joints, robot, where, mapping.angle_unit)
        _position_check(p, rows, robot, frame, mapping, where)
    return Measurements(
        q,
        p,
        quats,
        rows,
        where,
        _find_duplicates(q, rows),
        optional[0],
        std * mapping.scale_to_m if layout.stds else None,
        optional[1],
        optional[2],
    )


class _Parts:
    """Takes the value array's columns in the order of :meth:`_Layout.columns`."""

    def __init__(self, values: np.ndarray):
        self.values, self.at = values, 0

    def take(self, count: int) -> np.ndarray:
        out = self.values[:, self.at : self.at + count]
        self.at += count
        return out

    def point(self, layout: _Layout) -> np.ndarray:
        """Shape (N, 3): each axis the sum of its parts, in the file's unit."""
        axes = [self.take(len(parts)) for parts in layout.positions]
        if all(axis.shape[1] == 1 for axis in axes):
            return np.concatenate(axes, axis=1)  # one column each: no sum, the same bits
        return np.column_stack([axis.sum(axis=1) for axis in axes])


def _joint_angles(q: np.ndarray, mapping: Mapping, robot) -> np.ndarray:
    """Joint values in rad (m for prismatic joints): degrees converted where declared."""
    if mapping.angle_unit == "rad":
        return q
    revolute = _revolute(robot, q.shape[1])
    return np.where(revolute[None, :], np.deg2rad(q), q)
