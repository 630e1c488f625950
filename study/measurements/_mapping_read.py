"""Reading column mappings: from a TOML file, a dict, a ready name or a one-line string."""

from __future__ import annotations

import os
import re
import tomllib
from pathlib import Path

from study.errors import MeasurementError
from study.resources import mappings_dir
from study.validation import did_you_mean

from ._mapping import (
    COLUMN_KEYS,
    OPTION_KEYS,
    POSITION_KEYS,
    Mapping,
    is_column_key,
)
from ._tokens import _read_text, _short

_NAME = re.compile(r"[A-Za-z0-9_.-]+")


def _mapping_from_table(table: dict, source: str) -> Mapping:
    """A :class:`Mapping` from a TOML-like table (column keys flat or under ``columns``)."""
    where = f"mapping {source}"
    allowed = COLUMN_KEYS + OPTION_KEYS + ("columns", "description")
    columns: dict[str, str | tuple[str, ...]] = {}
    for key, value in table.items():
        if not isinstance(key, str) or (key not in allowed and not is_column_key(key)):
            raise MeasurementError(
                f"{where}: unknown key {_short(key)}{did_you_mean(str(key), allowed)}; "
                f"expected one of {', '.join(allowed)}"
            )
        if is_column_key(key):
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
    """A :class:`Mapping` from ``"x=x1,y=y1,...,unit=mm,ignore=col"`` (``ignore`` may repeat).

    ``x=a+b`` reads the point's x as the sum of columns a and b.
    """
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
        if key not in OPTION_KEYS and not is_column_key(key):
            raise MeasurementError(
                f"{where}: item {number}: unknown key {key!r}"
                f"{did_you_mean(key, COLUMN_KEYS + OPTION_KEYS)}; "
                f"expected one of {', '.join(COLUMN_KEYS + OPTION_KEYS)}"
            )
        if key == "ignore":
            ignore.append(value)
        elif key in POSITION_KEYS and "+" in value:  # a sum of columns: x=x_t+x_dif
            if key in table:
                raise MeasurementError(
                    f"{where}: item {number}: key {key!r} is given twice; expected each key once "
                    "(only 'ignore' may repeat)"
                )
            table[key] = [part.strip() for part in value.split("+")]
        elif key in table:
            raise MeasurementError(
                f"{where}: item {number}: key {key!r} is given twice; expected each key once "
                "(only 'ignore' may repeat)"
            )
        else:
            table[key] = value
    table["ignore"] = ignore
    return _mapping_from_table(table, _short(text, 60))


def _is_file(text: str) -> bool:
    try:
        return Path(text).is_file()
    except (OSError, ValueError):
        return False


def available_mappings() -> list[str]:
    """Names of the ready mappings in ``configs/mappings/``."""
    return sorted(p.stem for p in mappings_dir().glob("*.toml"))


def read_mapping(path_or_string: Mapping | dict | str | os.PathLike) -> Mapping:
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
