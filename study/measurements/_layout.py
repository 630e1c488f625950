"""Which file columns a read uses: the header checked, each key's column(s) found.

A key is read from the column the mapping names (or its own name, or for a joint with a
robot, the URDF joint's name); ``x``, ``y`` or ``z`` may be the sum of several columns.
Every other column must be listed under ``ignore``. A file whose header does not split
at the mapping's delimiter gets a hint saying what it looks like (another separator,
decimal commas).
"""

from __future__ import annotations

from dataclasses import dataclass

from study.errors import MeasurementError
from study.validation import did_you_mean

from ._mapping import (
    COLUMN_KEYS,
    IGNORE_ALL,
    JOINT_KEYS,
    ORIENTATION_COLUMNS,
    PAYLOAD_KEY,
    POSITION_KEYS,
    QUATERNION_KEYS,
    STD_KEYS,
    TEMPERATURE_KEY,
    TIME_KEY,
    Mapping,
    joint_keys,
)
from ._tokens import _COMMA_NUMBER, _Column, _is_number, _listing, _short

#: Separators a file may look like it uses, with how a message names them.
_SEPARATORS = ((";", "';'"), ("\t", "tab"), (",", "','"), ("|", "'|'"))


def _expected_header(n_joints: int = len(JOINT_KEYS)) -> str:
    return ",".join(joint_keys(n_joints) + POSITION_KEYS) + "[," + ",".join(QUATERNION_KEYS) + "]"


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


def _raw_data_line(text: str) -> str:
    """The first non-blank line after the header line, as written (for hints only)."""
    start, seen_header = 0, False
    while start < len(text):
        end = text.find("\n", start)
        end = len(text) if end < 0 else end
        line = text[start:end].rstrip("\r")
        if line.strip():
            if seen_header:
                return line
            seen_header = True
        start = end + 1
    return ""


def _separator_hint(fields: list[str], mapping: Mapping, sample: str = "") -> str:
    """What a line that did not split at the delimiter looks like, or ``""``."""
    if len(fields) != 1:
        return ""
    expected = {"\t": "tab"}.get(mapping.delimiter, repr(mapping.delimiter))
    for sep, label in _SEPARATORS:
        if sep == mapping.delimiter or sep not in fields[0]:
            continue
        commas = [c.strip() for c in sample.split(sep) if _COMMA_NUMBER.fullmatch(c.strip())]
        commas.sort(key=lambda cell: "e" in cell.lower())  # a plain one first, if any
        if sep != "," and commas and mapping.decimal != ",":
            return (
                f"; the file looks {label}-separated with decimal commas (e.g. "
                f"{_short(commas[0])}), expected {expected}; declare delimiter = {sep!r} and "
                "decimal = ',' in the column mapping"
            )
        return f"; the file looks {label}-separated, expected {expected}"
    return ""


@dataclass(frozen=True)
class _Layout:
    """The columns read: joints, the point's axes (each a sum of parts), the optional rest."""

    joints: list[_Column]
    positions: list[list[_Column]]
    orientation: list[_Column]
    kind: str
    payload: _Column | None
    stds: list[_Column]
    temperature: _Column | None
    time: _Column | None

    def columns(self) -> list[_Column]:
        """Every column read, in the order of the value array: joints, point parts, ..."""
        optional = [c for c in (self.payload, self.temperature, self.time) if c is not None]
        parts = [c for axis in self.positions for c in axis]
        return self.joints + parts + self.orientation + self.stds + optional


def _found(header: list[str], limit: int = 60) -> str:
    """The header's columns for a message; one unsplit field cut to ``limit`` characters."""
    if len(header) > 1 or len(header[0]) <= limit:
        return _listing(header)
    return header[0][: limit - 3] + "..."


class _Finder:
    """Finds the column(s) of a key in a header, or raises naming what is there."""

    def __init__(self, header, mapping: Mapping, robot, line: int, where: str, sample: str):
        self.header, self.mapping, self.robot = header, mapping, robot
        self.line, self.where, self.sample = line, where, sample
        self.index = {name: i for i, name in enumerate(header)}

    def _joints(self) -> int:
        return 6 if self.robot is None else len(self.robot.joint_names)

    def has(self, key: str) -> bool:
        return all(name in self.index for name in self.mapping.names(key))

    def __call__(self, key: str) -> list[_Column]:
        return [self._one(key, name) for name in self.mapping.names(key)]

    def _one(self, key: str, name: str) -> _Column:
        mapping, index = self.mapping, self.index
        joint = key[0] == "q" and key[1:].isdigit()
        if joint and key not in mapping.columns and name not in index and self.robot is not None:
            urdf_name = self.robot.joint_names[int(key[1:]) - 1]
            if urdf_name in index:
                name = urdf_name
        if name in index:
            return _Column(key, name, index[name])
        origin = f" for {key} (mapping {mapping.source})" if name != key else ""
        mapped = sum(1 for k in mapping.columns if k[0] == "q" and k[1:].isdigit())
        if joint and self.robot is not None and mapped and mapped != self._joints():
            origin += f" (the robot {self.robot.name} has {self._joints()} joints, "
            origin += f"the mapping {mapping.source} names {mapped})"
        taken = {n for k in COLUMN_KEYS for n in mapping.names(k)}
        hint = did_you_mean(name, [h for h in self.header if h not in taken])
        raise MeasurementError(
            f"{self.where}: line {self.line}: missing column {name!r}{origin}{hint}; "
            f"found columns {_found(self.header)}"
            f"{_separator_hint(self.header, mapping, self.sample)}; "
            f"expected {_expected_header(self._joints())}, or a column mapping"
        )


def _optional(find: _Finder, key: str) -> _Column | None:
    """The column of an optional key: read when mapped (then required) or present."""
    if key in find.mapping.columns or find.has(key):
        return find(key)[0]
    return None


def _layout(header: list[str], line: int, mapping: Mapping, robot, where: str, sample: str = ""):
    """The used columns (a :class:`_Layout`); unknown columns refused unless ignored."""
    find = _Finder(header, mapping, robot, line, where, sample)
    mapped = [int(k[1:]) for k in mapping.columns if k[0] == "q" and k[1:].isdigit()]
    # a SerialRobot: any number; without a robot, as many as the mapping names (at least 6)
    n_joints = getattr(robot, "n_joints", max([len(JOINT_KEYS), *mapped]))
    joints = [c for k in joint_keys(n_joints) for c in find(k)]
    positions = [find(k) for k in POSITION_KEYS]
    kind = mapping.orientation
    if kind == "auto":
        kind = "quaternion" if any(find.has(k) for k in QUATERNION_KEYS) else "none"
    orientation = [] if kind == "none" else [c for k in ORIENTATION_COLUMNS[kind] for c in find(k)]
    std_mapped = any(k in mapping.columns or find.has(k) for k in STD_KEYS)
    stds = [c for k in STD_KEYS for c in find(k)] if std_mapped else []
    layout = _Layout(
        joints,
        positions,
        orientation,
        kind,
        _optional(find, PAYLOAD_KEY),
        stds,
        _optional(find, TEMPERATURE_KEY),
        _optional(find, TIME_KEY),
    )
    used: dict[int, str] = {}
    for c in layout.columns():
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
    return layout
