"""Robot descriptions by name or path, and loading them into one :class:`Robot` type.

A robot description is a TOML file in ``robots/`` (or anywhere, by path)::

    name = "ur5"
    urdf = "example-robot-data:ur5"     # or a path relative to the TOML file
    base_frame = "base"                 # every position read or written is in this frame
    tool_frame = "tool0"
    [limits]                            # used to sample measurement configurations
    lower_rad = [...]                   # 6 values
    upper_rad = [...]
    [dh]                                # nominal modified D-H rows (alpha_{i-1}, a_{i-1}, theta_i, d_i)
    alpha_rad = [...]
    a_m = [...]
    theta_rad = [...]
    d_m = [...]
    [payload]                           # optional: where a carried product's mass sits
    com_in_tool_mm = [0.0, 0.0, 50.0]   # its centre of mass in the tool frame (default origin)
    [workcell]                          # optional: the mounting plane, a tracker (_workcell.py)
    plane_height_m = 0.0

The ``[dh]`` table is a check only: the robot's D-H table is derived from the URDF's joint
axes (:func:`~study.kinematics.dh_from_chain`), and loading refuses a file whose table the
derivation does not reproduce. A description may instead name its chain's joints
(``[chain]``, :mod:`study.kinematics._serial`) or give a D-H table of any length
(``[dh_table]``, :mod:`study.kinematics._dhtable`); every one loads as the same
:class:`~study.kinematics.Robot` (:mod:`study.kinematics._arm`).

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> robot = load_robot("ur5")
    >>> robot.tool_position(np.zeros(6)).round(5)
    array([-0.81725, -0.19145, -0.00549])
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from study.errors import ConfigError
from study.resources import robots_dir
from study.validation import check_keys, check_type

from ._arm import CHAIN_TOL_M, Robot
from ._dh import N_JOINTS, DHTable
from ._dhtable import TableRobot, is_table_description, read_table_spec
from ._serial import RobotSpec, read_serial_spec
from ._workcell import read_workcell

__all__ = ["CHAIN_TOL_M", "Robot", "RobotSpec", "available_robots", "load_robot", "read_spec"]


_SPEC_KEYS = {
    "name",
    "urdf",
    "base_frame",
    "tool_frame",
    "limits",
    "dh",
    "description",
    "payload",
    "workcell",
}


def _payload_com(raw: dict, path: Path) -> np.ndarray | None:
    """The optional ``[payload] com_in_tool_mm = [x, y, z]``, as (3,) m."""
    payload = raw.get("payload")
    if payload is None:
        return None
    if not isinstance(payload, dict):
        raise ConfigError(f"{path}: key 'payload' must be a table [payload]")
    check_keys(payload, {"com_in_tool_mm"}, f"{path} [payload]")
    return _floats(payload, "com_in_tool_mm", f"{path} [payload]", 3) * 1e-3


def available_robots() -> list[str]:
    """The names of the robot descriptions in ``robots/``, sorted."""
    return sorted(p.stem for p in robots_dir().glob("*.toml"))


def _resolve_spec_path(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    path = Path(text)
    if path.suffix == ".toml" or path.is_file() or "/" in text:
        if not path.is_file():
            raise ConfigError(f"{path}: robot description file not found")
        return path
    candidate = robots_dir() / f"{text}.toml"
    if not candidate.is_file():
        names = available_robots()
        raise ConfigError(f"robot {text!r} not found: available robots are {', '.join(names)}")
    return candidate


def _urdf_location(value: str, spec_path: Path) -> tuple[Path, tuple[Path, ...]]:
    if value.startswith("example-robot-data:"):
        import example_robot_data
        from example_robot_data.robots_loader import ROBOTS

        key = value.split(":", 1)[1]
        if key not in ROBOTS:
            raise ConfigError(f"{spec_path}: key 'urdf': example-robot-data has no robot {key!r}")
        loader = ROBOTS[key]
        relative = Path(loader.path) / loader.urdf_subpath / loader.urdf_filename
        model_path = Path(example_robot_data.getModelPath(str(relative)))
        return model_path / relative, (model_path, model_path.parent.parent)
    path = (spec_path.parent / value).resolve()
    return path, (path.parent, path.parent.parent)


def _floats(table: dict, key: str, where: str, n: int = N_JOINTS) -> np.ndarray:
    value = table.get(key)
    if (
        not isinstance(value, list)
        or len(value) != n
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    ):
        raise ConfigError(f"{where}: key {key!r} must be a list of {n} numbers, found {value!r}")
    return np.array(value, dtype=float)


def _read_toml(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from None


def read_spec(name_or_path: str | Path) -> RobotSpec:
    """Read and validate a robot description with a URDF (``[dh]`` or ``[chain]``)."""
    path = _resolve_spec_path(name_or_path)
    raw = _read_toml(path)
    if "chain" in raw:
        return read_serial_spec(path, raw, _urdf_location, _payload_com(raw, path))
    check_keys(raw, _SPEC_KEYS, str(path))
    for key in ("name", "urdf", "base_frame", "tool_frame"):
        check_type(key, raw.get(key), str, str(path))
    limits, dh = raw.get("limits"), raw.get("dh")
    if not isinstance(limits, dict) or not isinstance(dh, dict):
        raise ConfigError(f"{path}: tables [limits] and [dh] are required")
    check_keys(limits, {"lower_rad", "upper_rad"}, f"{path} [limits]")
    check_keys(dh, {"alpha_rad", "a_m", "theta_rad", "d_m"}, f"{path} [dh]")
    lower = _floats(limits, "lower_rad", f"{path} [limits]")
    upper = _floats(limits, "upper_rad", f"{path} [limits]")
    if np.any(lower >= upper):
        raise ConfigError(f"{path} [limits]: lower_rad must be below upper_rad for every joint")
    table = DHTable(
        *(_floats(dh, k, f"{path} [dh]") for k in ("alpha_rad", "a_m", "theta_rad", "d_m"))
    )
    urdf_path, package_dirs = _urdf_location(raw["urdf"], path)
    return RobotSpec(
        raw["name"],
        urdf_path,
        package_dirs,
        raw["base_frame"],
        raw["tool_frame"],
        None,
        {},
        lower,
        upper,
        path,
        payload_com_in_tool_m=_payload_com(raw, path),
        dh_check=table,
        workcell=read_workcell(raw, path),
    )


_CACHE: dict[str, Robot] = {}


def load_robot(name_or_path: str | Path = "ur5") -> Robot:
    """Load a robot by name (``robots/<name>.toml``) or by the path of such a file."""
    spec_path = _resolve_spec_path(name_or_path).resolve()
    key = str(spec_path)
    if key not in _CACHE:
        raw = _read_toml(spec_path)
        if is_table_description(raw):  # a [dh_table]: the model built from the table, no URDF
            table = read_table_spec(spec_path, raw, _payload_com(raw, spec_path))
            _CACHE[key] = TableRobot(table)
        else:
            _CACHE[key] = Robot(read_spec(spec_path))
    return _CACHE[key]
