"""How far a measuring device moved between two registrations of the same arm.

Example:
    >>> import numpy as np
    >>> move = station_move(np.eye(4), np.diag([1.0, 1.0, 1.0, 1.0]))
    >>> move["distance_mm"], move["rotation_deg"]
    (0.0, 0.0)
"""

from __future__ import annotations

from typing import Any

import numpy as np


def station_move(before: np.ndarray, after: np.ndarray) -> dict[str, Any]:
    """How far a device moved: the new device frame in the old one, ``before · after⁻¹``.

    Args:
        before: (4, 4) the base in the old device frame.
        after: (4, 4) the base in the new device frame.

    Returns:
        ``{"device_new_in_device_old": (4, 4), "translation_mm": (3,), "distance_mm",
        "rotation_deg"}``: the new device's origin in the old frame (mm), its distance,
        and the angle of the rotation between the frames.
    """
    move = np.asarray(before, float) @ np.linalg.inv(np.asarray(after, float))
    cosine = np.clip((np.trace(move[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)
    return {
        "device_new_in_device_old": move,
        "translation_mm": move[:3, 3] * 1e3,
        "distance_mm": float(np.linalg.norm(move[:3, 3]) * 1e3),
        "rotation_deg": float(np.degrees(np.arccos(cosine))),
    }
