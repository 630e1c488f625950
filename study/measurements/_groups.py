"""Posture groups, as FIGAROH reports a held-out session: repeated, new, out of range.

A calibration judged on another session of postures is judged on three kinds of rows:

``repeated``: every joint within :data:`REPEAT_TOL` (rad, or m for a prismatic joint) of
    one training posture: the same posture measured again (another day, another
    approach);
``new``: not repeated, every joint inside the training rows' range widened by
    :data:`RANGE_MARGIN` on each side: interpolation;
``out of range``: some joint beyond it: extrapolation.

Example:
    >>> import numpy as np
    >>> training = np.array([[0.0, 0.0], [1.0, 1.0]])
    >>> posture_groups(training, np.array([[0.005, 0.0], [0.5, 0.5], [1.2, 0.0]])).tolist()
    ['repeated', 'new', 'out of range']
    >>> group_rms_mm(np.array(["new", "new"]), np.array([3.0, 4.0]))
    {'repeated': None, 'new': 3.5355339059327378, 'out of range': None}
"""

from __future__ import annotations

import numpy as np

#: The groups, in the order they are reported.
POSTURE_GROUPS = ("repeated", "new", "out of range")
#: A posture repeats a training one when every joint is this close (rad, or m), FIGAROH's 0.01.
REPEAT_TOL = 0.01
#: A new posture lies inside the training range of every joint widened by this (rad, or m).
RANGE_MARGIN = 0.05


def posture_groups(q_training: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The group of each row of q relative to the training postures.

    Args:
        q_training: (M, n) the training rows' joint values, rad (m for prismatic joints).
        q: (N, n) the rows to label, same units.

    Returns:
        (N,) strings, each one of :data:`POSTURE_GROUPS`.
    """
    q_training, q = np.atleast_2d(q_training), np.atleast_2d(q)
    close = np.abs(q[:, None, :] - q_training[None, :, :]) <= REPEAT_TOL
    repeated = np.any(np.all(close, axis=2), axis=1)
    low = q_training.min(axis=0) - RANGE_MARGIN
    high = q_training.max(axis=0) + RANGE_MARGIN
    inside = np.all((q >= low) & (q <= high), axis=1)
    return np.where(repeated, POSTURE_GROUPS[0], np.where(inside, *POSTURE_GROUPS[1:]))


def group_rms_mm(groups: np.ndarray, error_mm: np.ndarray) -> dict[str, float | None]:
    """The RMS of ``error_mm`` (N,) over each group's rows (None for an empty group), mm."""
    out: dict[str, float | None] = {}
    for name in POSTURE_GROUPS:
        mask = np.asarray(groups) == name
        out[name] = float(np.sqrt(np.mean(np.square(error_mm[mask])))) if mask.any() else None
    return out
