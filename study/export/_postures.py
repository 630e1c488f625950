"""The training postures of a calibration: ``training_postures.csv`` in its folder.

``study predict`` labels each row it predicts as a repeated, new or out-of-range posture
relative to these (:func:`study.measurements.posture_groups`), as FIGAROH reports a
held-out session. One header row ``q1..qn``, then one training row each, in rad (m for
a prismatic joint): the format of ``plan.csv``, so
:func:`study.planning.read_plan` reads it back.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: The file in a calibration folder.
POSTURES_FILE = "training_postures.csv"


def joint_table_csv(q: np.ndarray, names: list[str]) -> str:
    """The text of a joint table: the header ``names``, then each row of q (N, len(names)).

    ``training_postures.csv`` and ``plan.csv`` (:func:`study.planning.plan_csv`) are both
    written by it; numbers as ``repr`` (they read back exactly).
    """
    lines = [",".join(names)] + [",".join(repr(float(v)) for v in row) for row in q]
    return "\n".join(lines) + "\n"


def write_training_postures(folder: Path, q: np.ndarray) -> None:
    """Write the training rows' joint values (N, n) as ``training_postures.csv``."""
    q = np.atleast_2d(np.asarray(q, float))
    text = joint_table_csv(q, [f"q{j + 1}" for j in range(q.shape[1])])
    (Path(folder) / POSTURES_FILE).write_text(text, encoding="utf-8")
