"""Measurement files written in the project's format."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from study.errors import OutputError
from study.measurements import (
    PAYLOAD_KEY,
    POSITION_KEYS,
    QUATERNION_KEYS,
    Measurements,
    joint_keys,
)


def format_measurements(measurements: Measurements) -> str:
    r"""The project-format CSV text of ``measurements`` (``repr`` floats, ``\\n`` endings)."""
    header = joint_keys(measurements.q.shape[1]) + POSITION_KEYS
    blocks = [measurements.q, measurements.positions_m]
    if measurements.quaternions is not None:
        header += QUATERNION_KEYS
        blocks.append(measurements.quaternions)
    if measurements.has_payload:
        header += (PAYLOAD_KEY,)
        blocks.append(measurements.payload_kg[:, None])
    data = np.hstack(blocks).reshape(len(measurements), len(header))
    lines = [",".join(header)]
    lines += [",".join(repr(float(v)) for v in row) for row in data.tolist()]
    return "\n".join(lines) + "\n"


def write_measurements(path, measurements: Measurements) -> None:
    r"""Write measurements in the project's format, deterministically.

    Same data, same bytes: header ``q1..qn,x,y,z`` (n joints, 6 for a UR) (``,qw,qx,qy,qz`` when there are
    quaternions, ``,payload_kg`` when a row carries a payload), positions in m, shortest round-trip floats (``repr``), ``\\n`` endings,
    UTF-8 without byte-order mark. An existing file is replaced.

    Args:
        path: the output file (str or Path).
        measurements: what to write.

    Raises:
        OutputError: the file cannot be written.
    """
    data = format_measurements(measurements).encode("utf-8")
    try:
        Path(path).write_bytes(data)
    except (OSError, ValueError) as error:
        reason = getattr(error, "strerror", None) or str(error)
        raise OutputError(f"{path}: cannot write the measurements ({reason})") from None
