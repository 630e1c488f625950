"""Column mappings: how a file's columns map onto the project's names, with their units.

A mapping is a TOML file, a dict, or a ``"x=x1,y=y1,...,unit=mm"`` string: it names the
file's columns, declares the position unit (m or mm, never guessed) and the orientation
columns (quaternion, roll-pitch-yaw or rotation vector). See ``docs/measurements.md``.
"""

from __future__ import annotations

import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from study.errors import MeasurementError
from study.resources import mappings_dir
from study.validation import did_you_mean

from ._tokens import _read_text, _short

JOINT_KEYS = ("q1", "q2", "q3", "q4", "q5", "q6")
POSITION_KEYS = ("x", "y", "z")
QUATERNION_KEYS = ("qw", "qx", "qy", "qz")
RPY_KEYS = ("roll", "pitch", "yaw")
ROTVEC_KEYS = ("rx", "ry", "rz")
PAYLOAD_KEY = "payload_kg"  # optional: the mass at the tool, kg
ORIENTATION_COLUMNS = {"quaternion": QUATERNION_KEYS, "rpy": RPY_KEYS, "rotvec": ROTVEC_KEYS}
COLUMN_KEYS = JOINT_KEYS + POSITION_KEYS + QUATERNION_KEYS + RPY_KEYS + ROTVEC_KEYS + (PAYLOAD_KEY,)
OPTION_KEYS = ("unit", "orientation", "rpy_convention", "ignore")
ORIENTATIONS = ("auto", "none", "quaternion", "rpy", "rotvec")
# Both names give R = Rz(yaw) Ry(pitch) Rx(roll); SciPy's sequence for it is extrinsic "xyz".
RPY_CONVENTIONS = {"xyz-extrinsic": "xyz", "zyx-intrinsic": "xyz"}
UNIT_TO_M = {"m": 1.0, "mm": 1e-3}
IGNORE_ALL = "*"

_NAME = re.compile(r"[A-Za-z0-9_.-]+")
#: Joint keys beyond q6, for arms of more joints (q7, q8, ...: the robot says how many).
_EXTRA_JOINT = re.compile(r"q([7-9]|[1-9][0-9])")


def is_column_key(key: object) -> bool:
    """Whether ``key`` is a project column key: one of :data:`COLUMN_KEYS`, or q7, q8, ..."""
    return isinstance(key, str) and (key in COLUMN_KEYS or bool(_EXTRA_JOINT.fullmatch(key)))


def joint_keys(n: int) -> tuple[str, ...]:
    """The joint column keys of an arm of ``n`` joints: ``q1..qn``."""
    return tuple(f"q{i + 1}" for i in range(n))


@dataclass(frozen=True)
class Mapping:
    """How a CSV file's columns map onto the project's names, with its units.

    Attributes:
        columns: project key -> file column name, for any of ``q1..q6`` (``q7``... for
            longer arms), ``x, y, z``,
            ``qw, qx, qy, qz``, ``roll, pitch, yaw`` (rad) and ``rx, ry, rz`` (rotation
            vector, rad) and ``payload_kg`` (the mass at the tool, kg; optional). A key
            not given reads the column of its own name.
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
            if not is_column_key(key):
                raise MeasurementError(
                    f"{where}: unknown key {key!r}{did_you_mean(key, COLUMN_KEYS + OPTION_KEYS)}; "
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
            hint = did_you_mean(value, choices) if isinstance(value, str) else ""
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
        extra = sorted((k for k in self.columns if k not in COLUMN_KEYS), key=lambda k: int(k[1:]))
        items = [f"{key}={self.columns[key]}" for key in COLUMN_KEYS if key in self.columns]
        items += [f"{key}={self.columns[key]}" for key in extra]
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
        if key not in OPTION_KEYS and not is_column_key(key):
            raise MeasurementError(
                f"{where}: item {number}: unknown key {key!r}"
                f"{did_you_mean(key, COLUMN_KEYS + OPTION_KEYS)}; "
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
