"""Column mappings: how a file's columns map onto the project's names, with their units.

A mapping is a TOML file, a dict, or a ``"x=x1,y=y1,...,unit=mm"`` string: it names the
file's columns, declares the position unit (m or mm, never guessed) and the orientation
columns (quaternion, roll-pitch-yaw or rotation vector). See ``docs/measurements.md``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from study.errors import MeasurementError
from study.validation import did_you_mean

from ._tokens import _short

JOINT_KEYS = ("q1", "q2", "q3", "q4", "q5", "q6")
POSITION_KEYS = ("x", "y", "z")
QUATERNION_KEYS = ("qw", "qx", "qy", "qz")
RPY_KEYS = ("roll", "pitch", "yaw")
ROTVEC_KEYS = ("rx", "ry", "rz")
PAYLOAD_KEY = "payload_kg"  # optional: the mass at the tool, kg
#: Optional per-row standard deviations of x, y, z, in the position unit.
STD_KEYS = ("sx", "sy", "sz")
#: Optional columns read and carried (``calibrate --drift`` models them): temperature (deg C), time (s).
TEMPERATURE_KEY = "temperature_c"
TIME_KEY = "time_s"
ORIENTATION_COLUMNS = {"quaternion": QUATERNION_KEYS, "rpy": RPY_KEYS, "rotvec": ROTVEC_KEYS}
COLUMN_KEYS = (
    JOINT_KEYS
    + POSITION_KEYS
    + QUATERNION_KEYS
    + RPY_KEYS
    + ROTVEC_KEYS
    + (PAYLOAD_KEY,)
    + STD_KEYS
    + (TEMPERATURE_KEY, TIME_KEY)
)
OPTION_KEYS = (
    "unit",
    "angle_unit",
    "orientation",
    "rpy_convention",
    "delimiter",
    "decimal",
    "ignore",
)
ORIENTATIONS = ("auto", "none", "quaternion", "rpy", "rotvec")
# Both names give R = Rz(yaw) Ry(pitch) Rx(roll); SciPy's sequence for it is extrinsic "xyz".
RPY_CONVENTIONS = {"xyz-extrinsic": "xyz", "zyx-intrinsic": "xyz"}
UNIT_TO_M = {"m": 1.0, "mm": 1e-3}
#: The unit of the joint columns (revolute joints; a prismatic joint is always m).
ANGLE_UNITS = ("rad", "deg")
#: Field separators: the character, or its name (the only way to write a tab or a comma in
#: the one-line form).
DELIMITERS = {",": ",", ";": ";", "\t": "\t", "|": "|", "tab": "\t", "comma": ",", "semicolon": ";"}
#: Decimal marks: "." or "," (a decimal comma, as spreadsheets in many locales export).
DECIMALS = {".": ".", ",": ",", "point": ".", "comma": ","}
IGNORE_ALL = "*"

#: Joint keys beyond q6, for arms of more joints (q7, q8, ...: the robot says how many).
_EXTRA_JOINT = re.compile(r"q([7-9]|[1-9][0-9])")


def is_column_key(key: object) -> bool:
    """Whether ``key`` is a project column key: one of :data:`COLUMN_KEYS`, or q7, q8, ..."""
    return isinstance(key, str) and (key in COLUMN_KEYS or bool(_EXTRA_JOINT.fullmatch(key)))


def joint_keys(n: int) -> tuple[str, ...]:
    """The joint column keys of an arm of ``n`` joints: ``q1..qn``."""
    return tuple(f"q{i + 1}" for i in range(n))


def _names_of(value: object) -> tuple[str, ...] | None:
    """The file columns a key's value names: one string, or a list summed; None if bad."""
    names = [value] if isinstance(value, str) else value
    if not isinstance(names, (list, tuple)) or not names:
        return None
    if not all(isinstance(name, str) and name.strip() for name in names):
        return None
    return tuple(names)


@dataclass(frozen=True)
class Mapping:
    """How a CSV file's columns map onto the project's names, with its units.

    Attributes:
        columns: project key -> file column name, for any of ``q1..q6`` (``q7``... for
            longer arms), ``x, y, z``,
            ``qw, qx, qy, qz``, ``roll, pitch, yaw`` (rad) and ``rx, ry, rz`` (rotation
            vector, rad), ``payload_kg`` (the mass at the tool, kg; optional), ``sx, sy,
            sz`` (per-row standard deviations of x, y, z, in ``unit``; optional, all three
            or none), ``temperature_c`` (deg C) and ``time_s`` (s), read and carried, the
            drift variables of ``calibrate --drift`` (optional). A key not given reads the column of its own name.
            ``x``, ``y`` or ``z`` may name a list of columns (a tuple once read): the
            point is then their sum, e.g. a commanded point plus its measured error.
        unit: the unit of the position columns, ``"m"`` or ``"mm"`` (declared, never guessed).
        angle_unit: the unit of the (revolute) joint columns, ``"rad"`` or ``"deg"``;
            degrees are turned into rad on reading.
        orientation: ``"auto"`` (quaternion if its columns are there, else none), ``"none"``,
            ``"quaternion"``, ``"rpy"`` or ``"rotvec"``. Mapping any roll/pitch/yaw (or
            rx/ry/rz, or qw..qz) key makes ``"auto"`` that kind.
        rpy_convention: for ``"rpy"``: ``"xyz-extrinsic"`` (alias ``"zyx-intrinsic"``), that is
            R = Rz(yaw) Ry(pitch) Rx(roll), as ``pinocchio.rpy.rpyToMatrix``.
        delimiter: the field separator: ``","`` (default), ``";"``, ``"|"`` or a tab
            (``"tab"``, ``"comma"``, ``"semicolon"``: names also taken).
        decimal: the decimal mark of the used number cells: ``"."`` (default) or ``","``
            (names ``"point"``, ``"comma"``); a decimal comma needs another delimiter.
        ignore: file columns to skip; ``"*"`` skips every column not used.
        source: where the mapping came from, for messages (not compared).
    """

    columns: dict[str, str | tuple[str, ...]] = field(default_factory=dict)
    unit: str = "m"
    orientation: str = "auto"
    rpy_convention: str = "xyz-extrinsic"
    ignore: tuple[str, ...] = ()
    source: str = field(default="<mapping>", compare=False)
    angle_unit: str = "rad"
    delimiter: str = ","
    decimal: str = "."

    def __post_init__(self) -> None:
        where = f"mapping {self.source}"
        if not isinstance(self.columns, dict):
            raise MeasurementError(f"{where}: 'columns' must be a table of key = column name")
        columns: dict[str, str | tuple[str, ...]] = {}
        for key, value in self.columns.items():
            if not is_column_key(key):
                raise MeasurementError(
                    f"{where}: unknown key {key!r}{did_you_mean(key, COLUMN_KEYS + OPTION_KEYS)}; "
                    f"expected a column key: {', '.join(COLUMN_KEYS)}"
                )
            names = _names_of(value)
            if names is None or (len(names) > 1 and key not in POSITION_KEYS):
                summed = (
                    " (a list of columns summed: x, y or z only)" if key in POSITION_KEYS else ""
                )
                raise MeasurementError(
                    f"{where}: key {key!r}: found {_short(value)}; expected a non-empty "
                    f"column name{summed or ' (a list of columns is summed for x, y, z only)'}"
                )
            columns[key] = names[0] if len(names) == 1 else names
        object.__setattr__(self, "columns", columns)
        self._check_columns(where)
        self._check_options(where)
        ignore = (self.ignore,) if isinstance(self.ignore, str) else self.ignore
        if not isinstance(ignore, (tuple, list)) or not all(
            isinstance(name, str) and name.strip() for name in ignore
        ):
            raise MeasurementError(
                f"{where}: key 'ignore': found {_short(self.ignore)}; "
                "expected a list of column names (or '*')"
            )
        object.__setattr__(self, "ignore", tuple(ignore))
        object.__setattr__(self, "orientation", self._resolved_orientation(where))

    def _check_columns(self, where: str) -> None:
        seen: dict[str, str] = {}
        for key in self.columns:
            for name in self.names(key):
                if name in seen:
                    raise MeasurementError(
                        f"{where}: keys {seen[name]!r} and {key!r} both name the file column "
                        f"{name!r}; expected one key per column"
                    )
                seen[name] = key
        stds = [k for k in STD_KEYS if k in self.columns]
        if stds and len(stds) != len(STD_KEYS):
            missing = [k for k in STD_KEYS if k not in self.columns]
            raise MeasurementError(
                f"{where}: key {stds[0]!r} is given without {', '.join(map(repr, missing))}; "
                f"expected all of {', '.join(STD_KEYS)} (the standard deviations of x, y, z) or none"
            )

    def _check_options(self, where: str) -> None:
        self._check_choice("unit", self.unit, tuple(UNIT_TO_M))
        self._check_choice("angle_unit", self.angle_unit, ANGLE_UNITS)
        self._check_choice("orientation", self.orientation, ORIENTATIONS)
        self._check_choice("rpy_convention", self.rpy_convention, tuple(RPY_CONVENTIONS))
        self._check_choice("delimiter", self.delimiter, tuple(DELIMITERS))
        self._check_choice("decimal", self.decimal, tuple(DECIMALS))
        object.__setattr__(self, "delimiter", DELIMITERS[self.delimiter])
        object.__setattr__(self, "decimal", DECIMALS[self.decimal])
        if self.delimiter == self.decimal:
            raise MeasurementError(
                f"{where}: key 'decimal': {self.decimal!r} is also the delimiter; expected "
                "another delimiter with a decimal comma, e.g. delimiter = ';'"
            )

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

    def names(self, key: str) -> tuple[str, ...]:
        """The file columns read for the project key ``key`` (several: summed)."""
        value = self.columns.get(key, key)
        return (value,) if isinstance(value, str) else value

    def column(self, key: str) -> str:
        """The file column read for the project key ``key`` (a sum as ``"a+b"``)."""
        return "+".join(self.names(key))

    def as_cli_string(self) -> str:
        """The ``"key=value,..."`` form of this mapping (``read_mapping`` reads it back)."""
        extra = sorted((k for k in self.columns if k not in COLUMN_KEYS), key=lambda k: int(k[1:]))
        keys = [key for key in COLUMN_KEYS if key in self.columns] + extra
        items = [f"{key}={self.column(key)}" for key in keys]
        items.append(f"unit={self.unit}")
        if self.angle_unit != "rad":
            items.append(f"angle_unit={self.angle_unit}")
        if self.orientation != "auto":
            items.append(f"orientation={self.orientation}")
        if self.orientation == "rpy":
            items.append(f"rpy_convention={self.rpy_convention}")
        if self.delimiter != ",":
            items.append("delimiter=" + {"\t": "tab"}.get(self.delimiter, self.delimiter))
        if self.decimal != ".":
            items.append("decimal=comma")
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
