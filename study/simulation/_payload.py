"""The products a simulated cell carries: payload masses, fixed or drawn from a range.

A payload spec is a mass in kg (``"2"``) or a range ``"low:high"`` (``"0:5"``), each pose
then carrying a mass drawn uniformly from it (seeded). Masses are >= 0.

Example:
    >>> import numpy as np
    >>> payload_range("0:5")
    (0.0, 5.0)
    >>> draw_payloads((2.0, 2.0), 3, np.random.default_rng(0)).tolist()
    [2.0, 2.0, 2.0]
"""

from __future__ import annotations

import math

import numpy as np

from study.errors import ConfigError


def payload_range(
    spec: str | float | list | tuple, where: str = "--payload-kg"
) -> tuple[float, float]:
    """``(low, high)``, kg, of a payload spec: a mass, ``"low:high"`` or a pair [low, high].

    Raises:
        ConfigError: not a number or a range of numbers, negative, or low > high.
    """
    if isinstance(spec, (list, tuple)):
        parts = list(spec)
    elif isinstance(spec, (int, float)) and not isinstance(spec, bool):
        parts = [spec]
    else:
        parts = str(spec).split(":")
    try:
        values = [float(p) for p in parts]
    except (TypeError, ValueError):
        values = []
    if len(values) not in (1, 2) or not all(math.isfinite(v) for v in values):
        raise ConfigError(
            f"{where}: found {spec!r}; expected a mass in kg (2) or a range low:high (0:5)"
        )
    low, high = values[0], values[-1]
    if low < 0 or high < low:
        raise ConfigError(f"{where}: found {spec!r}; expected masses >= 0 kg, low <= high")
    return low, high


def draw_payloads(span: tuple[float, float], n: int, rng: np.random.Generator) -> np.ndarray:
    """Shape (n,): masses drawn uniformly from ``span`` (kg); a single mass when low = high."""
    low, high = span
    if low == high:
        return np.full(n, low)
    return rng.uniform(low, high, n)
