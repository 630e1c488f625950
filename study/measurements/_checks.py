"""Plausibility checks of read measurements: unit quaternions, joint limits, reach.

Each refusal names the line, what was found and what was expected, with a hint where the
numbers suggest a cause (millimetres read as metres, degrees as radians, a device frame).
"""

from __future__ import annotations

import numpy as np

from study.errors import MeasurementError

from ._mapping import Mapping
from ._tokens import _more

QUATERNION_NORM_TOL = 1e-3  # |norm - 1| allowed for a measured quaternion
JOINT_LIMIT_TOL_RAD = 1e-6  # joint angles may pass the URDF limits by this much
REACH_FACTOR = 1.2  # a marker or tool may stick out beyond the URDF tool frame
REACH_MARGIN_M = 0.05  # plus this, m
MIN_PLAUSIBLE_SPREAD_M = 0.01  # a rescaled point cloud smaller than this is no calibration set
MM_PER_M = 1000.0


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


def _revolute(robot, n: int) -> np.ndarray:
    """Shape (n,) bool: which joints are revolute (all, without a robot)."""
    kinds = getattr(robot, "joint_kinds", ("revolute",) * n)
    return np.array([kind != "prismatic" for kind in kinds], dtype=bool)


def _check_stds(std: np.ndarray, rows: np.ndarray, columns, unit: str, where: str) -> None:
    """Standard deviations must be > 0 (finiteness is the tokenizer's)."""
    bad = np.argwhere(~(std > 0.0))
    if bad.size:
        i, j = bad[0]
        more = _more(int((~(std > 0.0)).any(axis=1).sum()))
        raise MeasurementError(
            f"{where}: line {rows[i]}, {columns[j].label()}: found {std[i, j]:g} {unit}{more}; "
            f"expected a standard deviation > 0 {unit}"
        )


def _joint_limit_check(
    q: np.ndarray, rows: np.ndarray, joints, robot, where: str, angle_unit: str = "rad"
) -> None:
    lower = np.asarray(robot.model.lowerPositionLimit, dtype=float)
    upper = np.asarray(robot.model.upperPositionLimit, dtype=float)
    bad = (q < lower - JOINT_LIMIT_TOL_RAD) | (q > upper + JOINT_LIMIT_TOL_RAD)
    if not bad.any():
        return
    i, j = np.argwhere(bad)[0]
    value = q[i, j]
    n_rows = int(bad.any(axis=1).sum())
    more = _more(n_rows)
    prismatic = not _revolute(robot, q.shape[1])[j]
    unit = "m" if prismatic else angle_unit
    degrees = not prismatic and abs(value) > 2 * np.pi and lower[j] <= np.deg2rad(value) <= upper[j]
    degrees = degrees and angle_unit == "rad"
    millimetres = prismatic and abs(value) > 1.0 and lower[j] <= value * 1e-3 <= upper[j]
    hint = (
        "; looks like degrees? expected rad, or angle_unit = 'deg' in a column mapping"
        if degrees
        else ""
    )
    hint += "; looks like millimetres? expected m" if millimetres else ""
    shown = (lambda v: np.rad2deg(v)) if unit == "deg" else (lambda v: v)
    raise MeasurementError(
        f"{where}: line {rows[i]}, {joints[j].label()}: found {shown(value):.6g} {unit}{more}; "
        f"expected within the URDF limits [{shown(lower[j]):.6g}, {shown(upper[j]):.6g}] {unit} "
        f"of {robot.name}'s {'prismatic ' if prismatic else ''}joint {robot.joint_names[j]!r}{hint}"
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
