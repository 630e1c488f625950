"""Measurement files: a strict reader and a deterministic writer of the project's CSV format.

A measurement file has a header row, then one row per measured pose::

    q1,q2,q3,q4,q5,q6,x,y,z[,qw,qx,qy,qz]

``q1..q6`` are joint angles in rad, ``x,y,z`` the measured tool point in m (in the robot's
base frame, or in a measurement-device frame), and the optional ``qw,qx,qy,qz`` the measured
tool orientation as a unit quaternion. A UTF-8 byte-order mark and CRLF line endings are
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

import csv
import difflib
import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from study.errors import MeasurementError
from study.resources import mappings_dir

JOINT_KEYS = ("q1", "q2", "q3", "q4", "q5", "q6")
POSITION_KEYS = ("x", "y", "z")
QUATERNION_KEYS = ("qw", "qx", "qy", "qz")
RPY_KEYS = ("roll", "pitch", "yaw")
ROTVEC_KEYS = ("rx", "ry", "rz")
ORIENTATION_COLUMNS = {"quaternion": QUATERNION_KEYS, "rpy": RPY_KEYS, "rotvec": ROTVEC_KEYS}
COLUMN_KEYS = JOINT_KEYS + POSITION_KEYS + QUATERNION_KEYS + RPY_KEYS + ROTVEC_KEYS
OPTION_KEYS = ("unit", "orientation", "rpy_convention", "ignore")
ORIENTATIONS = ("auto", "none", "quaternion", "rpy", "rotvec")
# Both names give R = Rz(yaw) Ry(pitch) Rx(roll); SciPy's sequence for it is extrinsic "xyz".
RPY_CONVENTIONS = {"xyz-extrinsic": "xyz", "zyx-intrinsic": "xyz"}
UNIT_TO_M = {"m": 1.0, "mm": 1e-3}
FRAMES = ("base", "device")
IGNORE_ALL = "*"

QUATERNION_NORM_TOL = 1e-3  # |norm - 1| allowed for a measured quaternion
JOINT_LIMIT_TOL_RAD = 1e-6  # joint angles may pass the URDF limits by this much
REACH_FACTOR = 1.2  # a marker or tool may stick out beyond the URDF tool frame
REACH_MARGIN_M = 0.05  # plus this, m
MIN_PLAUSIBLE_SPREAD_M = 0.01  # a rescaled point cloud smaller than this is no calibration set
MM_PER_M = 1000.0

_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_NAME = re.compile(r"[A-Za-z0-9_.-]+")


def _short(value: object, limit: int = 40) -> str:
    """``repr`` of a found value, cut to ``limit`` characters."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 4] + "...'"


def _listing(names, limit: int = 16) -> str:
    names = list(names)
    shown = ", ".join(names[:limit])
    return shown + (f", ... ({len(names)} in all)" if len(names) > limit else "")


def _more(count: int) -> str:
    """`` (and K more rows)`` for K = count - 1 > 0 further offending rows."""
    if count <= 1:
        return ""
    return f" (and {count - 1} more row{'s' if count > 2 else ''})"


def _suggest(word: str, choices) -> str:
    near = difflib.get_close_matches(word, list(choices), n=1)
    return f"; did you mean {near[0]!r}?" if near else ""


# --------------------------------------------------------------------------------------
# Column mapping
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Mapping:
    """How a CSV file's columns map onto the project's names, with its units.

    Attributes:
        columns: project key -> file column name, for any of ``q1..q6``, ``x, y, z``,
            ``qw, qx, qy, qz``, ``roll, pitch, yaw`` (rad) and ``rx, ry, rz`` (rotation
            vector, rad). A key not given reads the column of its own name.
        unit: the unit of the position columns, ``"m"`` or ``"mm"`` (declared, never guessed).
        orientation: ``"auto"`` (quaternion if its columns are there, else none), ``"none"``,
            ``"quaternion"``, ``"rpy"`` or ``"rotvec"``. Mapping any roll/pitch/yaw (or
            rx/ry/rz, or qw..qz) key makes ``"auto"`` that kind.
        rpy_convention: for ``"rpy"``: ``"xyz-extrinsic"`` (alias ``"zyx-intrinsic"``), that is
            R = Rz(yaw) Ry(pitch) Rx(roll), as ``pinocchio.rpy.rpyToMatrix``.
        ignore: file columns to skip; ``"*"`` skips every column not used.
        source: where the mapping came from, for messages (not compared).
    """

    columns: dict[str, str] = field(default_factory=dict)
    unit: str = "m"
    orientation: str = "auto"
    rpy_convention: str = "xyz-extrinsic"
    ignore: tuple[str, ...] = ()
    source: str = field(default="<mapping>", compare=False)

    def __post_init__(self) -> None:
        where = f"mapping {self.source}"
        if not isinstance(self.columns, dict):
            raise MeasurementError(f"{where}: 'columns' must be a table of key = column name")
        for key, name in self.columns.items():
            if key not in COLUMN_KEYS:
                raise MeasurementError(
                    f"{where}: unknown key {key!r}{_suggest(key, COLUMN_KEYS + OPTION_KEYS)}; "
                    f"expected a column key: {', '.join(COLUMN_KEYS)}"
                )
            if not isinstance(name, str) or not name.strip():
                raise MeasurementError(
                    f"{where}: key {key!r}: found {_short(name)}; expected a non-empty column name"
                )
        seen: dict[str, str] = {}
        for key, name in self.columns.items():
            if name in seen:
                raise MeasurementError(
                    f"{where}: keys {seen[name]!r} and {key!r} both name the file column "
                    f"{name!r}; expected one key per column"
                )
            seen[name] = key
        self._check_choice("unit", self.unit, tuple(UNIT_TO_M))
        self._check_choice("orientation", self.orientation, ORIENTATIONS)
        self._check_choice("rpy_convention", self.rpy_convention, tuple(RPY_CONVENTIONS))
        ignore = (self.ignore,) if isinstance(self.ignore, str) else self.ignore
        if not isinstance(ignore, (tuple, list)) or not all(
            isinstance(name, str) and name.strip() for name in ignore
        ):
            raise MeasurementError(
                f"{where}: key 'ignore': found {_short(self.ignore)}; "
                "expected a list of column names (or '*')"
            )
        object.__setattr__(self, "ignore", tuple(ignore))
        object.__setattr__(self, "columns", dict(self.columns))
        object.__setattr__(self, "orientation", self._resolved_orientation(where))

    def _check_choice(self, key: str, value: object, choices: tuple[str, ...]) -> None:
        if value not in choices:
            hint = _suggest(value, choices) if isinstance(value, str) else ""
            raise MeasurementError(
                f"mapping {self.source}: key {key!r}: found {_short(value)}{hint}; "
                f"expected one of {', '.join(repr(c) for c in choices)}"
            )

    def _resolved_orientation(self, where: str) -> str:
        kinds = [k for k, keys in ORIENTATION_COLUMNS.items() if set(keys) & set(self.columns)]
        if len(kinds) > 1:
            raise MeasurementError(
                f"{where}: columns are mapped for more than one orientation ({', '.join(kinds)}); "
                "expected one of quaternion, rpy or rotvec"
            )
        if self.orientation == "auto":
            return kinds[0] if kinds else "auto"
        if kinds and kinds[0] != self.orientation:
            keys = sorted(set(ORIENTATION_COLUMNS[kinds[0]]) & set(self.columns))
            raise MeasurementError(
                f"{where}: key {keys[0]!r} is one of the {kinds[0]} columns but orientation is "
                f"{self.orientation!r}; expected orientation = {kinds[0]!r} or no {kinds[0]} keys"
            )
        return self.orientation

    @property
    def scale_to_m(self) -> float:
        """Factor from the file's position unit to m."""
        return UNIT_TO_M[self.unit]

    def column(self, key: str) -> str:
        """The file column read for the project key ``key``."""
        return self.columns.get(key, key)

    def as_cli_string(self) -> str:
        """The ``"key=value,..."`` form of this mapping (``read_mapping`` reads it back)."""
        items = [f"{key}={self.columns[key]}" for key in COLUMN_KEYS if key in self.columns]
        items.append(f"unit={self.unit}")
        if self.orientation != "auto":
            items.append(f"orientation={self.orientation}")
        if self.orientation == "rpy":
            items.append(f"rpy_convention={self.rpy_convention}")
        items += [f"ignore={name}" for name in self.ignore]
        for item in items:
            if item.count("=") != 1 or "," in item or item != item.strip():
                raise MeasurementError(
                    f"mapping {self.source}: {item!r} cannot be written as key=value; "
                    "expected a TOML file for it"
                )
        return ",".join(items)


FIGAROH_UR10E_MAPPING = Mapping(
    columns={
        "q1": "shoulder_pan_joint",
        "q2": "shoulder_lift_joint",
        "q3": "elbow_joint",
        "q4": "wrist_1_joint",
        "q5": "wrist_2_joint",
        "q6": "wrist_3_joint",
        "x": "x1",
        "y": "y1",
        "z": "z1",
        "roll": "phix1",
        "pitch": "phiy1",
        "yaw": "phiz1",
    },
    unit="m",
    orientation="rpy",
    rpy_convention="xyz-extrinsic",
    source="FIGAROH_UR10E_MAPPING",
)
"""The mapping of FIGAROH's UR10e file (``configs/mappings/figaroh_ur10e.toml``): positions
in m in the camera's frame (read with ``frame="device"``), phi columns as pinocchio RPY."""


def _mapping_from_table(table: dict, source: str) -> Mapping:
    """A :class:`Mapping` from a TOML-like table (column keys flat or under ``columns``)."""
    where = f"mapping {source}"
    allowed = COLUMN_KEYS + OPTION_KEYS + ("columns", "description")
    columns: dict[str, str] = {}
    for key, value in table.items():
        if not isinstance(key, str) or key not in allowed:
            raise MeasurementError(
                f"{where}: unknown key {_short(key)}{_suggest(str(key), allowed)}; "
                f"expected one of {', '.join(allowed)}"
            )
        if key in COLUMN_KEYS:
            columns[key] = value
    nested = table.get("columns", {})
    if not isinstance(nested, dict):
        raise MeasurementError(
            f"{where}: key 'columns': found {_short(nested)}; expected a table of key = column name"
        )
    for key, value in nested.items():
        if key in columns:
            raise MeasurementError(
                f"{where}: key {key!r} is given twice (at the top and in [columns]); expected once"
            )
        columns[key] = value
    if not isinstance(table.get("description", ""), str):
        raise MeasurementError(f"{where}: key 'description' must be a string")
    options = {key: table[key] for key in OPTION_KEYS if key in table}
    ignore = options.pop("ignore", ())
    return Mapping(columns=columns, ignore=ignore, source=source, **options)


def _mapping_from_cli(text: str) -> Mapping:
    """A :class:`Mapping` from ``"x=x1,y=y1,...,unit=mm,ignore=col"`` (``ignore`` may repeat)."""
    where = f"mapping {_short(text, 60)}"
    table: dict[str, object] = {}
    ignore: list[str] = []
    for number, item in enumerate(text.split(","), start=1):
        key, sep, value = (part.strip() for part in item.partition("="))
        if not sep or not key or not value:
            raise MeasurementError(
                f"{where}: item {number} {_short(item.strip())} is not key=value; "
                "expected e.g. 'x=x1,y=y1,z=z1,unit=mm'"
            )
        if key not in COLUMN_KEYS + OPTION_KEYS:
            raise MeasurementError(
                f"{where}: item {number}: unknown key {key!r}"
                f"{_suggest(key, COLUMN_KEYS + OPTION_KEYS)}; "
                f"expected one of {', '.join(COLUMN_KEYS + OPTION_KEYS)}"
            )
        if key == "ignore":
            ignore.append(value)
        elif key in table:
            raise MeasurementError(
                f"{where}: item {number}: key {key!r} is given twice; expected each key once "
                "(only 'ignore' may repeat)"
            )
        else:
            table[key] = value
    table["ignore"] = ignore
    return _mapping_from_table(table, _short(text, 60))


def _read_text(path: Path, what: str) -> str:
    """The text of a UTF-8 file (byte-order mark dropped), or a one-line error."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise MeasurementError(f"{path}: no such file; expected {what}") from None
    except IsADirectoryError:
        raise MeasurementError(f"{path}: is a directory; expected {what}") from None
    except (OSError, ValueError) as error:
        reason = getattr(error, "strerror", None) or str(error)
        raise MeasurementError(f"{path}: cannot be read ({reason}); expected {what}") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        start = error.start + (3 if data.startswith(b"\xef\xbb\xbf") else 0)
        line = data[:start].count(b"\n") + 1
        raise MeasurementError(
            f"{path}: line {line}: byte 0x{data[start]:02x} is not UTF-8; expected UTF-8 text"
        ) from None


def _is_file(text: str) -> bool:
    try:
        return Path(text).is_file()
    except (OSError, ValueError):
        return False


def available_mappings() -> list[str]:
    """Names of the ready mappings in ``configs/mappings/``."""
    return sorted(p.stem for p in mappings_dir().glob("*.toml"))


def read_mapping(path_or_string) -> Mapping:
    """Read a column mapping.

    Args:
        path_or_string: a :class:`Mapping` (returned as is); a dict (the TOML table); a path
            to a TOML file; the name of a file in ``configs/mappings/`` (``"figaroh_ur10e"``);
            or a ``"key=value,..."`` string such as ``"x=x1,y=y1,z=z1,unit=mm"``.

    Returns:
        The validated mapping.

    Raises:
        MeasurementError: unreadable file, bad TOML, unknown key (the nearest valid key is
            suggested), a value of the wrong kind.

    Example:
        >>> from study.measurements import read_mapping
        >>> m = read_mapping("x=X,y=Y,z=Z,q1=shoulder_pan_joint,unit=mm")
        >>> m.column("x"), m.column("q1"), m.column("q2"), m.scale_to_m
        ('X', 'shoulder_pan_joint', 'q2', 0.001)
        >>> read_mapping("figaroh_ur10e").columns["x"]
        'x1'
        >>> read_mapping("x=X,unti=mm")
        Traceback (most recent call last):
        ...
        study.errors.MeasurementError: mapping 'x=X,unti=mm': item 2: ... did you mean 'unit'?...
    """
    if isinstance(path_or_string, Mapping):
        return path_or_string
    if isinstance(path_or_string, dict):
        return _mapping_from_table(path_or_string, "<dict>")
    if isinstance(path_or_string, os.PathLike):
        return _read_mapping_file(Path(path_or_string))
    if not isinstance(path_or_string, str):
        raise MeasurementError(
            f"mapping: found a {type(path_or_string).__name__}; "
            "expected a TOML path, a 'key=value,...' string or a dict"
        )
    text = path_or_string
    if _is_file(text):
        return _read_mapping_file(Path(text))
    if "=" in text:
        return _mapping_from_cli(text)
    if _NAME.fullmatch(text) and _is_file(str(mappings_dir() / f"{text}.toml")):
        return _read_mapping_file(mappings_dir() / f"{text}.toml")
    raise MeasurementError(
        f"mapping {_short(text, 60)}: no such file, no ready mapping of that name "
        f"(available: {', '.join(available_mappings()) or 'none'}), and not a 'key=value,...' "
        "string; expected e.g. 'x=x1,y=y1,z=z1,unit=mm'"
    )


def _read_mapping_file(path: Path) -> Mapping:
    text = _read_text(path, "a column mapping in TOML")
    try:
        table = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError) as error:
        raise MeasurementError(
            f'mapping {path}: not valid TOML: {error}; expected lines such as unit = "mm"'
        ) from None
    return _mapping_from_table(table, str(path))


# --------------------------------------------------------------------------------------
# Measurements
# --------------------------------------------------------------------------------------
def _find_duplicates(q: np.ndarray, rows: np.ndarray) -> tuple[tuple[int, int], ...]:
    """Pairs (first line, later line) of rows with identical joint angles."""
    first: dict[tuple[float, ...], int] = {}
    pairs = []
    for i, key in enumerate(map(tuple, q.tolist())):
        if key in first:
            pairs.append((int(rows[first[key]]), int(rows[i])))
        else:
            first[key] = i
    return tuple(pairs)


def _frozen_array(value, width: int, name: str, source: str) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise MeasurementError(f"{source}: {name} is not an array of numbers") from None
    if array.ndim != 2 or array.shape[1] != width:
        raise MeasurementError(f"{source}: {name} has shape {array.shape}; expected (N, {width})")
    if not np.all(np.isfinite(array)):
        raise MeasurementError(f"{source}: {name} holds NaN or inf; expected finite numbers")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Measurements:
    """Measured poses: joint angles and tool points, with where each came from.

    Arrays are read-only copies.

    Attributes:
        q: shape (N, 6), joint angles, rad.
        positions_m: shape (N, 3), measured tool points, m (base or device frame).
        quaternions: shape (N, 4), measured tool orientations (w, x, y, z), norm within
            ``QUATERNION_NORM_TOL`` of 1 as read (not renormalised), or None.
        rows: shape (N,), int, the 1-based line of each row in the file (header = line 1);
            default 2..N+1.
        source: the file path as given (or a label such as ``"<memory>"``).
        duplicates: pairs (first line, later line) of rows with identical ``q``; reported,
            not dropped. Default (None): computed from ``q``.
    """

    q: np.ndarray
    positions_m: np.ndarray
    quaternions: np.ndarray | None = None
    rows: np.ndarray | None = None
    source: str = "<memory>"
    duplicates: tuple[tuple[int, int], ...] | None = None

    def __post_init__(self) -> None:
        source = str(self.source)
        q = _frozen_array(self.q, 6, "q", source)
        n = q.shape[0]
        positions = _frozen_array(self.positions_m, 3, "positions_m", source)
        if positions.shape[0] != n:
            raise MeasurementError(
                f"{source}: positions_m has {positions.shape[0]} rows; expected {n} (as q)"
            )
        quats = self.quaternions
        if quats is not None:
            quats = _frozen_array(quats, 4, "quaternions", source)
            if quats.shape[0] != n:
                raise MeasurementError(
                    f"{source}: quaternions has {quats.shape[0]} rows; expected {n} (as q)"
                )
        rows = np.arange(2, n + 2) if self.rows is None else np.array(self.rows)
        if rows.shape != (n,) or not np.issubdtype(rows.dtype, np.integer):
            raise MeasurementError(
                f"{source}: rows has shape {rows.shape} and dtype {rows.dtype}; "
                f"expected ({n},) integers"
            )
        rows = rows.astype(np.int64)
        rows.setflags(write=False)
        duplicates = self.duplicates
        duplicates = (
            _find_duplicates(q, rows)
            if duplicates is None
            else tuple((int(a), int(b)) for a, b in duplicates)
        )
        for name, value in (
            ("q", q),
            ("positions_m", positions),
            ("quaternions", quats),
            ("rows", rows),
            ("source", source),
            ("duplicates", duplicates),
        ):
            object.__setattr__(self, name, value)

    @classmethod
    def from_arrays(
        cls, q, positions_m, quaternions=None, source: str = "<memory>"
    ) -> Measurements:
        """Measurements from arrays (q (N, 6) rad, positions (N, 3) m, quaternions (N, 4))."""
        return cls(q, positions_m, quaternions, None, source, None)

    def __len__(self) -> int:
        return self.q.shape[0]

    def subset(self, index) -> Measurements:
        """The rows selected by an int array (any order, repeats allowed) or a bool mask.

        Args:
            index: shape (K,) ints in [-N, N), or shape (N,) bool.

        Returns:
            A new :class:`Measurements` with the selected rows, their file lines, and the
            duplicates among them.
        """
        n = len(self)
        idx = np.atleast_1d(np.asarray(index))
        if idx.dtype == bool:
            if idx.shape != (n,):
                raise MeasurementError(
                    f"{self.source}: subset mask has shape {idx.shape}; expected ({n},)"
                )
            idx = np.flatnonzero(idx)
        elif idx.size == 0:
            idx = np.zeros(0, dtype=np.int64)
        elif not np.issubdtype(idx.dtype, np.integer) or idx.ndim != 1:
            raise MeasurementError(
                f"{self.source}: subset index has dtype {idx.dtype} and shape {idx.shape}; "
                "expected a 1-D int array or a bool mask"
            )
        if idx.size and (idx.min() < -n or idx.max() >= n):
            raise MeasurementError(
                f"{self.source}: subset index {int(idx.max() if idx.max() >= n else idx.min())} "
                f"is out of range; expected -{n} <= index < {n}"
            )
        quats = None if self.quaternions is None else self.quaternions[idx]
        return Measurements(self.q[idx], self.positions_m[idx], quats, self.rows[idx], self.source)


# --------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Column:
    """One used column: project key, file name, 0-based index in the row."""

    key: str
    name: str
    index: int

    def label(self) -> str:
        if self.name == self.key:
            return f"column {self.name!r}"
        return f"column {self.name!r} ({self.key})"


def _split(line: str, number: int, where: str) -> list[str]:
    """The stripped comma-separated fields of one line (double quotes allowed)."""
    if "\r" in line:
        raise MeasurementError(
            f"{where}: line {number}: carriage return inside a line; "
            "expected \\n or \\r\\n line endings"
        )
    if '"' not in line:  # what the CSV reader would return, without making one per line
        return [f.strip() for f in line.split(",")]
    try:
        fields = next(csv.reader([line], strict=True))
    except (csv.Error, StopIteration) as error:
        raise MeasurementError(
            f"{where}: line {number}: malformed CSV ({error}); "
            "expected comma-separated fields, quotes closed"
        ) from None
    return [f.strip() for f in fields]


def _lines(text: str, where: str):
    """Yield (1-based line number, fields) for each non-blank line."""
    for number, line in enumerate(text.split("\n"), start=1):
        line = line[:-1] if line.endswith("\r") else line
        if line.strip():
            yield number, _split(line, number, where)


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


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
    if key in JOINT_KEYS and key not in mapping.columns and name not in index and robot is not None:
        urdf_name = robot.joint_names[JOINT_KEYS.index(key)]
        if urdf_name in index:
            name = urdf_name
    if name in index:
        return _Column(key, name, index[name])
    origin = f" for {key} (mapping {mapping.source})" if name != key else ""
    taken = {mapping.column(k) for k in COLUMN_KEYS}
    hint = _suggest(name, [h for h in header if h not in taken])
    raise MeasurementError(
        f"{where}: line {line}: missing column {name!r}{origin}{hint}; "
        f"found columns {_listing(header)}{_separator_hint(header)}; "
        f"expected {_expected_header()}, or a column mapping"
    )


def _layout(header: list[str], line: int, mapping: Mapping, robot, where: str):
    """The used columns: joints (6), positions (3), orientation (0, 3 or 4) and its kind."""
    index = {name: i for i, name in enumerate(header)}

    def find(keys):
        return [_find_column(k, header, index, mapping, robot, line, where) for k in keys]

    joints, positions = find(JOINT_KEYS), find(POSITION_KEYS)
    kind = mapping.orientation
    if kind == "auto":
        present = [k for k in QUATERNION_KEYS if mapping.column(k) in index]
        kind = "quaternion" if present else "none"
    orientation = [] if kind == "none" else find(ORIENTATION_COLUMNS[kind])
    used: dict[int, str] = {}
    for c in joints + positions + orientation:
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
                    f"{_suggest(name, COLUMN_KEYS)}; expected {_expected_header()}; "
                    "to skip it, list it under 'ignore' in a column mapping"
                )
    return joints, positions, orientation, kind


def _number(cell: str, line: int, column: _Column, where: str, unit: str) -> float:
    if _NUMBER.fullmatch(cell):
        value = float(cell)
        if math.isfinite(value):
            return value
        raise MeasurementError(
            f"{where}: line {line}, {column.label()}: {_short(cell)} overflows a double; "
            "expected a finite number"
        )
    try:
        value = float(cell)
    except ValueError:
        value = 0.0
    if not math.isfinite(value):
        raise MeasurementError(
            f"{where}: line {line}, {column.label()}: found {_short(cell)}; "
            "expected a finite number (NaN and inf are not measurements)"
        )
    found = "an empty cell" if not cell else _short(cell)
    raise MeasurementError(
        f"{where}: line {line}, {column.label()}: found {found}; "
        f"expected a decimal number{f' in {unit}' if unit else ''}"
    )


def _units(kind: str, mapping: Mapping) -> dict[str, str]:
    units = dict.fromkeys(JOINT_KEYS, "rad") | dict.fromkeys(POSITION_KEYS, mapping.unit)
    units |= dict.fromkeys(QUATERNION_KEYS, "")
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


def _plain_numbers(cells: list[list[str]]) -> np.ndarray | None:
    """The cells as floats if every one is a finite plain decimal number, else None.

    ``float`` (and NumPy's conversion, which follows it) accepts exactly what
    :data:`_NUMBER` does, plus ``nan``/``inf`` (not finite), underscores and non-ASCII
    digits, which are ruled out here: the same values as :func:`_number` cell by cell, at
    a fraction of the cost.
    """
    flat = [cell for row in cells for cell in row]
    joined = ",".join(flat)
    if not joined.isascii() or "_" in joined:
        return None
    try:
        values = np.array(flat, dtype=float)
    except ValueError:
        return None
    return values if np.all(np.isfinite(values)) else None


def _check_quaternions(quats: np.ndarray, rows: np.ndarray, columns, where: str) -> None:
    norms = np.linalg.norm(quats, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > QUATERNION_NORM_TOL)
    if bad.size:
        i = bad[0]
        names = ", ".join(c.name for c in columns)
        more = _more(bad.size)
        raise MeasurementError(
            f"{where}: line {rows[i]}, columns {names}: quaternion "
            f"({', '.join(f'{v:.6g}' for v in quats[i])}) has norm {norms[i]:.6g}{more}; "
            f"expected a unit quaternion (norm 1 within {QUATERNION_NORM_TOL:g})"
        )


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


def _joint_limit_check(q: np.ndarray, rows: np.ndarray, joints, robot, where: str) -> None:
    lower = np.asarray(robot.model.lowerPositionLimit, dtype=float)
    upper = np.asarray(robot.model.upperPositionLimit, dtype=float)
    bad = (q < lower - JOINT_LIMIT_TOL_RAD) | (q > upper + JOINT_LIMIT_TOL_RAD)
    if not bad.any():
        return
    i, j = np.argwhere(bad)[0]
    value = q[i, j]
    n_rows = int(bad.any(axis=1).sum())
    more = _more(n_rows)
    degrees = abs(value) > 2 * np.pi and lower[j] <= np.deg2rad(value) <= upper[j]
    hint = "; looks like degrees? expected rad" if degrees else ""
    raise MeasurementError(
        f"{where}: line {rows[i]}, {joints[j].label()}: found {value:.6g} rad{more}; expected "
        f"within the URDF limits [{lower[j]:.6g}, {upper[j]:.6g}] rad of {robot.name}'s joint "
        f"{robot.joint_names[j]!r}{hint}"
    )


def _reach_limit_m(robot) -> float:
    return REACH_FACTOR * float(robot.reach_m) + REACH_MARGIN_M


def _position_problem(p: np.ndarray, limit: float, frame: str):
    """None if the points are plausible, else (kind, row index, distance m, rows failing)."""
    if frame == "base":
        distance = np.linalg.norm(p, axis=1)
        bad = np.flatnonzero(distance > limit)
        if bad.size:
            return "reach", int(bad[0]), float(distance[bad[0]]), int(bad.size)
    if len(p):
        spread = np.linalg.norm(p - p.mean(axis=0), axis=1)
        i = int(np.argmax(spread))
        if spread[i] > 2.0 * limit:
            return "spread", i, float(spread[i]), 1
    return None


def _spread_m(p: np.ndarray) -> float:
    """Largest distance of a point from the centroid of all, m (0 for no points)."""
    return float(np.linalg.norm(p - p.mean(axis=0), axis=1).max()) if len(p) else 0.0


def _plausible(p: np.ndarray, limit: float, frame: str) -> bool:
    if _position_problem(p, limit, frame) is not None:
        return False
    return len(p) < 2 or _spread_m(p) >= MIN_PLAUSIBLE_SPREAD_M


def _unit_hint(p: np.ndarray, limit: float, frame: str, mapping: Mapping) -> str:
    if mapping.unit == "m" and _plausible(p / MM_PER_M, limit, frame):
        return "; looks like millimetres? declare the unit in a column mapping: unit=mm"
    if mapping.unit == "mm" and _plausible(p * MM_PER_M, limit, frame):
        return "; looks like metres? the column mapping declares unit = 'mm'"
    if frame == "base" and _plausible(p, limit, "device"):
        return "; points in a measurement-device frame? read them with frame='device'"
    return ""


def _small_cloud_check(p: np.ndarray, rows, limit: float, frame: str, mapping: Mapping, where):
    """A file in m declared as mm shrinks to a speck: refuse it when x1000 would be right."""
    spread = _spread_m(p)
    small = mapping.unit == "mm" and 0 < spread < MIN_PLAUSIBLE_SPREAD_M
    if small and _plausible(p * MM_PER_M, limit, frame):
        i = int(np.argmax(np.linalg.norm(p - p.mean(axis=0), axis=1)))
        raise MeasurementError(
            f"{where}: line {rows[i]}: the points lie within {spread:.3g} m of their "
            f"centroid once read as mm; expected a calibration set spanning at least "
            f"{MIN_PLAUSIBLE_SPREAD_M:g} m; looks like metres? the column mapping "
            "declares unit = 'mm'"
        )


def _position_check(p: np.ndarray, rows, robot, frame: str, mapping: Mapping, where: str) -> None:
    limit = _reach_limit_m(robot)
    problem = _position_problem(p, limit, frame)
    if problem is None:
        _small_cloud_check(p, rows, limit, frame, mapping, where)
        return
    kind, i, value, count = problem
    hint = _unit_hint(p, limit, frame, mapping)
    point = ", ".join(f"{v:.6g}" for v in p[i])
    reach = f"the reach {robot.reach_m:.4g} m of {robot.name}"
    rule = f"{REACH_FACTOR:g} x {reach} + {REACH_MARGIN_M:g} m"
    if kind == "reach":
        more = _more(count)
        raise MeasurementError(
            f"{where}: line {rows[i]}: point ({point}) m is {value:.6g} m from the base "
            f"origin{more}; expected at most {limit:.4g} m ({rule}){hint}"
        )
    raise MeasurementError(
        f"{where}: line {rows[i]}: point ({point}) m is {value:.6g} m from the centroid of "
        f"all points; expected at most {2 * limit:.4g} m (twice {rule}){hint}"
    )


def read_measurements(path, *, mapping=None, robot=None, frame: str = "base") -> Measurements:
    """Read and validate a measurement CSV file.

    Args:
        path: the file (str or Path); messages name it as given.
        mapping: None (the project's column names, m), or anything :func:`read_mapping`
            takes: a :class:`Mapping`, dict, TOML path, ready-mapping name or
            ``"key=value,..."`` string.
        robot: a :class:`study.robot.Robot`, or None. When given: joint angles are checked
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
            f"{where}: frame {_short(frame)}{_suggest(str(frame), FRAMES)}; "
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
    joints, positions, orientation, kind = _layout(header, header_line, mapping, robot, where)
    columns = joints + positions + orientation
    values, rows = _parse_rows(lines, len(header), columns, _units(kind, mapping), where)
    q, p = values[:, :6], values[:, 6:9] * mapping.scale_to_m
    quats = None
    if kind == "quaternion":
        quats = values[:, 9:13]
        _check_quaternions(quats, rows, orientation, where)
    elif kind in ("rpy", "rotvec"):
        quats = _to_quaternions(kind, values[:, 9:12], mapping)
    if robot is not None:
        _joint_limit_check(q, rows, joints, robot, where)
        _position_check(p, rows, robot, frame, mapping, where)
    return Measurements(q, p, quats, rows, where, _find_duplicates(q, rows))
