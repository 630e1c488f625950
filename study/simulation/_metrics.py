"""ISO 9283 pose accuracy and repeatability, and a trimmed mean."""

from __future__ import annotations

import math

import numpy as np

#: RP = l̄ + 3 S_l of an isotropic Gaussian of per-axis sigma s is this many s.
RP_PER_SIGMA = 2 * math.sqrt(2 / math.pi) + 3 * math.sqrt(3 - 8 / math.pi)
REFERENCE_FIT_POSES = 500


def trimmed_mean(values) -> float:
    """The mean without the largest and the smallest value (as the paper does).

    >>> trimmed_mean([1.0, 2.0, 3.0, 10.0])
    2.5
    """
    values = sorted(float(v) for v in values)
    if len(values) < 3:
        return float(np.mean(values))
    return float(np.mean(values[1:-1]))


def iso9283(attained_m: np.ndarray, commanded_m: np.ndarray) -> dict:
    """ISO 9283 position accuracy AP and repeatability RP, mm, from attempts (n, 3) m."""
    barycentre = attained_m.mean(axis=0)
    distances = np.linalg.norm(attained_m - barycentre, axis=1)
    spread = float(np.std(distances, ddof=1)) if len(distances) > 1 else 0.0
    return {
        "AP_mm": float(np.linalg.norm(barycentre - commanded_m)) * 1e3,
        "RP_mm": (float(distances.mean()) + 3 * spread) * 1e3,
    }
