"""The validated container of measured poses: joint angles, tool points, orientations."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from study.errors import MeasurementError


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


def _frozen_array(value: ArrayLike, width: int | None, name: str, source: str) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise MeasurementError(f"{source}: {name} is not an array of numbers") from None
    if array.ndim == 2 and width is None and array.shape[1] >= 1:
        width = array.shape[1]  # joint angles: as many columns as the robot has joints
    if array.ndim != 2 or array.shape[1] != width:
        expected = "N, n joints" if width is None else f"N, {width}"
        raise MeasurementError(f"{source}: {name} has shape {array.shape}; expected ({expected})")
    if not np.all(np.isfinite(array)):
        raise MeasurementError(f"{source}: {name} holds NaN or inf; expected finite numbers")
    array.setflags(write=False)
    return array


def _payload(value: ArrayLike | None, n: int, rows: np.ndarray, source: str) -> np.ndarray:
    """Shape (N,) read-only payloads, kg: zeros for None; finite and >= 0, else an error."""
    if value is None:
        payload = np.zeros(n)
    else:
        payload = _frozen_array(
            np.reshape(np.asarray(value, float), (-1, 1)), 1, "payload_kg", source
        )[:, 0].copy()
        if payload.shape != (n,):
            raise MeasurementError(
                f"{source}: payload_kg has {payload.shape[0]} rows; expected {n} (as q)"
            )
        negative = np.flatnonzero(payload < 0)
        if negative.size:
            k = int(negative[0])
            raise MeasurementError(
                f"{source}: line {int(rows[k])}, column 'payload_kg': found {payload[k]:g}; "
                "expected a mass >= 0 kg"
            )
    payload.setflags(write=False)
    return payload


def _optional_rows(
    value: ArrayLike | None, width: int, n: int, rows: np.ndarray, name: str, source: str
) -> np.ndarray | None:
    """Shape (N,) (width 0) or (N, width) read-only finite values, or None."""
    if value is None:
        return None
    array = _frozen_array(value, width or None, name, source) if width else None
    if array is None:
        array = _frozen_array(np.reshape(np.asarray(value, float), (-1, 1)), 1, name, source)
    if array.shape[0] != n:
        raise MeasurementError(f"{source}: {name} has {array.shape[0]} rows; expected {n} (as q)")
    if name == "position_std_m":
        bad = np.argwhere(~(array > 0.0))
        if bad.size:
            i, j = bad[0]
            raise MeasurementError(
                f"{source}: line {int(rows[i])}: {name} of {'xyz'[j]} is {array[i, j]:g}; "
                "expected a standard deviation > 0 m"
            )
    if width == 0:
        array = array[:, 0].copy()
        array.setflags(write=False)
    return array


def _rows(value: ArrayLike | None, n: int, source: str) -> np.ndarray:
    """Shape (N,) read-only int64 file lines: 2..N+1 for None."""
    rows = np.arange(2, n + 2) if value is None else np.array(value)
    if rows.shape != (n,) or not np.issubdtype(rows.dtype, np.integer):
        raise MeasurementError(
            f"{source}: rows has shape {rows.shape} and dtype {rows.dtype}; "
            f"expected ({n},) integers"
        )
    rows = rows.astype(np.int64)
    rows.setflags(write=False)
    return rows


@dataclass(frozen=True, eq=False, init=False)
class Measurements:
    """Measured poses: joint angles and tool points, with where each came from.

    Arrays are read-only copies.

    Attributes:
        q: shape (N, n), joint angles, rad (m for a prismatic joint); n = 6 for a UR.
        positions_m: shape (N, 3), measured tool points, m (base or device frame).
        quaternions: shape (N, 4), measured tool orientations (w, x, y, z), norm within
            ``QUATERNION_NORM_TOL`` of 1 as read (not renormalised), or None.
        rows: shape (N,), int, the 1-based line of each row in the file (header = line 1);
            default 2..N+1.
        source: the file path as given (or a label such as ``"<memory>"``).
        duplicates: pairs (first line, later line) of rows with identical ``q``; reported,
            not dropped. Default (None): computed from ``q``.
        payload_kg: shape (N,), the mass at the tool when each pose was measured, kg,
            >= 0. Default (None): zeros (no payload).
        position_std_m: shape (N, 3), the stated standard deviation of each measured
            coordinate, m, > 0; or None (not stated). A fit weights rows by it together
            with the model error it estimates (see ``docs/measurements.md``).
        temperature_c: shape (N,), the temperature at each row, deg C, or None. Modelled
            by ``calibrate --drift temperature`` (:class:`study.models.DriftModel`).
        time_s: shape (N,), when each row was measured, s (any origin), or None.
            Modelled by ``calibrate --drift time``.
    """

    q: np.ndarray
    positions_m: np.ndarray
    quaternions: np.ndarray | None
    rows: np.ndarray
    source: str
    duplicates: tuple[tuple[int, int], ...]
    payload_kg: np.ndarray
    position_std_m: np.ndarray | None
    temperature_c: np.ndarray | None
    time_s: np.ndarray | None

    def __init__(
        self,
        q: ArrayLike,
        positions_m: ArrayLike,
        quaternions: ArrayLike | None = None,
        rows: ArrayLike | None = None,
        source: str = "<memory>",
        duplicates: tuple[tuple[int, int], ...] | None = None,
        payload_kg: ArrayLike | None = None,
        position_std_m: ArrayLike | None = None,
        temperature_c: ArrayLike | None = None,
        time_s: ArrayLike | None = None,
    ) -> None:
        """The attributes from any array-likes, checked and frozen (MeasurementError if not)."""
        source = str(source)
        q_rad = _frozen_array(q, None, "q", source)
        n = q_rad.shape[0]
        positions = _frozen_array(positions_m, 3, "positions_m", source)
        if positions.shape[0] != n:
            raise MeasurementError(
                f"{source}: positions_m has {positions.shape[0]} rows; expected {n} (as q)"
            )
        quats = (
            None if quaternions is None else _frozen_array(quaternions, 4, "quaternions", source)
        )
        if quats is not None and quats.shape[0] != n:
            raise MeasurementError(
                f"{source}: quaternions has {quats.shape[0]} rows; expected {n} (as q)"
            )
        lines = _rows(rows, n, source)
        pairs = (
            _find_duplicates(q_rad, lines)
            if duplicates is None
            else tuple((int(a), int(b)) for a, b in duplicates)
        )
        payload = _payload(payload_kg, n, lines, source)  # checked before the optional columns
        for name, value in (
            (
                "position_std_m",
                _optional_rows(position_std_m, 3, n, lines, "position_std_m", source),
            ),
            ("temperature_c", _optional_rows(temperature_c, 0, n, lines, "temperature_c", source)),
            ("time_s", _optional_rows(time_s, 0, n, lines, "time_s", source)),
            ("payload_kg", payload),
            ("q", q_rad),
            ("positions_m", positions),
            ("quaternions", quats),
            ("rows", lines),
            ("source", source),
            ("duplicates", pairs),
        ):
            object.__setattr__(self, name, value)

    @classmethod
    def from_arrays(
        cls,
        q: ArrayLike,
        positions_m: ArrayLike,
        quaternions: ArrayLike | None = None,
        source: str = "<memory>",
        payload_kg: ArrayLike | None = None,
        position_std_m: ArrayLike | None = None,
        temperature_c: ArrayLike | None = None,
        time_s: ArrayLike | None = None,
    ) -> Measurements:
        """Measurements from arrays.

        Shapes and units: q (N, n) rad (m for prismatic joints), positions (N, 3) m,
        quaternions (N, 4), payloads (N,) kg, standard deviations (N, 3) m,
        temperatures (N,) deg C, times (N,) s.
        """
        return cls(
            q,
            positions_m,
            quaternions,
            None,
            source,
            None,
            payload_kg,
            position_std_m,
            temperature_c,
            time_s,
        )

    @property
    def has_payload(self) -> bool:
        """Whether any row carries a payload (the CSV then has a ``payload_kg`` column)."""
        return bool(np.any(self.payload_kg))

    def __len__(self) -> int:
        return self.q.shape[0]

    def subset(self, index: ArrayLike) -> Measurements:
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

        def pick(array: np.ndarray | None) -> np.ndarray | None:
            return None if array is None else array[idx]

        return Measurements(
            self.q[idx],
            self.positions_m[idx],
            pick(self.quaternions),
            self.rows[idx],
            self.source,
            None,
            self.payload_kg[idx],
            pick(self.position_std_m),
            pick(self.temperature_c),
            pick(self.time_s),
        )
