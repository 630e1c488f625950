"""The CSV tokenizer: a file's text, its lines, their fields, and the numbers in them.

Also the few helpers that quote what was found in a message (cut to a readable length).
Cells are parsed in one NumPy call when every one is a plain decimal number (the fast
path); otherwise cell by cell, to name the first bad one.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from study.errors import MeasurementError

_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
#: A number with a decimal comma (``21,68``, ``-0,5e-3``), as many spreadsheets export.
_COMMA_NUMBER = re.compile(r"[+-]?[0-9]*,[0-9]+(?:[eE][+-]?[0-9]+)?")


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


def _split(line: str, number: int, where: str, delimiter: str = ",") -> list[str]:
    """The stripped fields of one line, split at ``delimiter`` (double quotes allowed)."""
    if "\r" in line:
        raise MeasurementError(
            f"{where}: line {number}: carriage return inside a line; "
            "expected \\n or \\r\\n line endings"
        )
    if '"' not in line:  # what the CSV reader would return, without making one per line
        return [f.strip() for f in line.split(delimiter)]
    try:
        fields = next(csv.reader([line], delimiter=delimiter, strict=True))
    except (csv.Error, StopIteration) as error:
        named = "comma" if delimiter == "," else repr(delimiter).replace("'\\t'", "tab")
        raise MeasurementError(
            f"{where}: line {number}: malformed CSV ({error}); "
            f"expected {named}-separated fields, quotes closed"
        ) from None
    return [f.strip() for f in fields]


def _lines(text: str, where: str, delimiter: str = ","):
    """Yield (1-based line number, fields) for each non-blank line."""
    for number, line in enumerate(text.split("\n"), start=1):
        line = line[:-1] if line.endswith("\r") else line
        if line.strip():
            yield number, _split(line, number, where, delimiter)


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _decimal_comma_hint(cell: str) -> str:
    """A hint for a number written with a decimal comma in a file read with '.'."""
    return (
        "; looks like a decimal comma? declare decimal = ',' in the column mapping"
        if (_COMMA_NUMBER.fullmatch(cell))
        else ""
    )


def _number(
    cell: str, line: int, column: _Column, where: str, unit: str, decimal: str = "."
) -> float:
    """The value of one cell, or a one-line error naming the line and the column."""
    found = "an empty cell" if not cell else _short(cell)
    if decimal == ",":
        if "." in cell:
            raise MeasurementError(
                f"{where}: line {line}, {column.label()}: found {found}; expected a decimal "
                f"number{f' in {unit}' if unit else ''} with a decimal comma (the mapping "
                "declares decimal = ',')"
            )
        cell = cell.replace(",", ".")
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
    hint = _decimal_comma_hint(cell) if decimal == "." else ""
    raise MeasurementError(
        f"{where}: line {line}, {column.label()}: found {found}; "
        f"expected a decimal number{f' in {unit}' if unit else ''}{hint}"
    )


def _plain_numbers(cells: list[list[str]], decimal: str = ".") -> np.ndarray | None:
    """The cells as floats if every one is a finite plain decimal number, else None.

    ``float`` (and NumPy's conversion, which follows it) accepts exactly what
    :data:`_NUMBER` does, plus ``nan``/``inf`` (not finite), underscores and non-ASCII
    digits, which are ruled out here: the same values as :func:`_number` cell by cell, at
    a fraction of the cost. With ``decimal=","`` the cells' commas are read as points
    (a cell holding a point is left to :func:`_number` to refuse).
    """
    flat = [cell for row in cells for cell in row]
    joined = ";".join(flat)
    if decimal == ",":
        if "." in joined:
            return None
        flat = [cell.replace(",", ".") for cell in flat]
        joined = ";".join(flat)
    if not joined.isascii() or "_" in joined:
        return None
    try:
        values = np.array(flat, dtype=float)
    except ValueError:
        return None
    return values if np.all(np.isfinite(values)) else None
