"""The cell around a robot: its mounting plane and a tracker, where the robot file declares them.

An optional ``[workcell]`` table of a robot description (any of its forms: ``[dh]``,
``[chain]`` or ``[dh_table]``)::

    [workcell]
    plane_height_m = 0.0          # the mounting plane: z = this in the base frame
    clearance_m = 0.05            # every link past the first joint stays this far above it
    housing_radius_m = 0.1        # the second link's mesh within this of its joint is exempt
    tracker_position_m = [2.0, 0.0, 0.5]   # a tracker in the base frame: line of sight tested
    incidence_deg = 30.0          # the marker's acceptance half-angle towards the tracker

Every key is optional, but ``clearance_m`` and ``housing_radius_m`` need
``plane_height_m`` (they describe the plane test) and ``incidence_deg`` needs
``tracker_position_m``. Without ``[workcell]`` (or without these keys) the feasibility
check (:class:`~study.kinematics.FeasibilityChecker`) makes no plane and no line-of-sight
test: it cannot know where a table or a tracker is. The housing radius exempts the part
of the second moving link that turns in place at the shoulder's height (a UR's shoulder
housing: its bottom is 3 cm above the plane whatever q).

Example:
    >>> from pathlib import Path
    >>> cell = read_workcell({"workcell": {"plane_height_m": 0.0}}, Path("arm.toml"))
    >>> cell.plane_height_m, cell.clearance_m, cell.tracker_position_m
    (0.0, 0.05, None)
    >>> read_workcell({}, Path("arm.toml")) is None
    True
    >>> read_workcell({"workcell": {"clearance_m": 0.1}}, Path("arm.toml"))
    Traceback (most recent call last):
    ...
    study.errors.ConfigError: arm.toml [workcell]: key 'clearance_m' needs 'plane_height_m' (where the mounting plane is)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from study.errors import ConfigError
from study.validation import Field, check_keys, check_type, check_value, is_number

#: The default clearance above the mounting plane, m.
PLANE_MARGIN_M = 0.05
#: The default acceptance half-angle of the marker towards the tracker, degrees.
INCIDENCE_DEG = 30.0

_KEYS = {
    "plane_height_m",
    "clearance_m",
    "housing_radius_m",
    "tracker_position_m",
    "incidence_deg",
}
_NEEDS = {
    "clearance_m": "plane_height_m",
    "housing_radius_m": "plane_height_m",
    "incidence_deg": "tracker_position_m",
}
_WHY = {"plane_height_m": "where the mounting plane is", "tracker_position_m": "where it is"}


@dataclass(frozen=True)
class Workcell:
    """A robot's ``[workcell]``, validated (see the module docstring).

    Attributes:
        plane_height_m: the mounting plane's height in the base frame, m (None: no plane).
        clearance_m: how far above the plane the links stay, m.
        housing_radius_m: the second link's vertices within this of its joint are exempt, m.
        tracker_position_m: (3,) the tracker in the base frame, m (None: no tracker).
        incidence_deg: the marker's acceptance half-angle, degrees.
    """

    plane_height_m: float | None = None
    clearance_m: float = PLANE_MARGIN_M
    housing_radius_m: float = 0.0
    tracker_position_m: tuple[float, float, float] | None = None
    incidence_deg: float = INCIDENCE_DEG


def read_workcell(raw: dict, path: Path) -> Workcell | None:
    """The ``[workcell]`` table of a robot description ``raw`` (read from ``path``), or None.

    Raises:
        ConfigError: not a table, an unknown key (with a did-you-mean), a value of the
            wrong type or range, a key without the one it needs.
    """
    if "workcell" not in raw:
        return None
    table, where = raw["workcell"], f"{path} [workcell]"
    if not isinstance(table, dict):
        raise ConfigError(f"{path}: key 'workcell' must be a table [workcell]")
    check_keys(table, _KEYS, where)
    for key, needed in _NEEDS.items():
        if key in table and needed not in table:
            raise ConfigError(f"{where}: key {key!r} needs {needed!r} ({_WHY[needed]})")
    fields = {
        "plane_height_m": Field(float),
        "clearance_m": Field(float, minimum=0),
        "housing_radius_m": Field(float, minimum=0),
        "incidence_deg": Field(float, above=0, maximum=90),
    }
    for key, field in fields.items():
        if key in table:
            check_value(key, table[key], field, where)
    tracker = table.get("tracker_position_m")
    if tracker is not None:
        check_type("tracker_position_m", tracker, list, where)
        if len(tracker) != 3 or not all(is_number(v) for v in tracker):
            raise ConfigError(
                f"{where}: key 'tracker_position_m': expected 3 numbers x, y, z (m), "
                f"found {tracker!r}"
            )
        tracker = tuple(float(v) for v in tracker)
    return Workcell(
        None if "plane_height_m" not in table else float(table["plane_height_m"]),
        float(table.get("clearance_m", PLANE_MARGIN_M)),
        float(table.get("housing_radius_m", 0.0)),
        tracker,
        float(table.get("incidence_deg", INCIDENCE_DEG)),
    )
