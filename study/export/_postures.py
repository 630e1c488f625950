"""The training postures of a calibration: ``training_postures.csv`` in its folder.

``study predict`` labels each row it predicts as a repeated, new or out-of-range posture
relative to these (:func:`study.measurements.posture_groups`), as FIGAROH reports a
held-out session. One header row ``q1..qn``, then one training row each, in rad (m for
a prismatic joint).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: The file in a calibration folder.
POSTURES_FILE = "training_postures.csv"


def write_training_postures(folder: Path, q: np.ndarray) -> None:
    """Write the training rows' joint values (N, n) as ``training_postures.csv``."""
    q = np.atleast_2d(np.asarray(q, float))
    header = ",".join(f"q{j + 1}" for j in range(q.shape[1]))
    lines = [header] + [",".join(repr(float(v)) for v in row) for row in q]
    (Path(folder) / POSTURES_FILE).write_text("\n".join(lines) + "\n", encoding="utf-8")


def load_training_postures(folder: Path) -> np.ndarray | None:
    """The training postures (N, n) of a calibration folder, or None (an older folder)."""
    path = Path(folder) / POSTURES_FILE
    if not path.is_file():
        return None
    lines = path.read_text(encoding="utf-8").splitlines()[1:]
    return np.array([[float(v) for v in line.split(",")] for line in lines if line])
