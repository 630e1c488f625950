"""The study config's payload keys: ``[truth] compliance`` and ``[device] payload_kg``.

``[truth] compliance = [c1, .., c6]``: the true robot's joint compliances, rad/Nm, six
numbers >= 0 (the joints twist under gravity and payload, see
:class:`study.simulation.TrueRobot`). ``[device] payload_kg``: the masses of the products
the cell picks, kg: a fixed mass (``2.0``) or a range ``[low, high]`` drawn uniformly;
each measured pose and each trial at the targets carries one. Both are checked here, in
one line naming the file, section and key, as the validator words the other keys.

Example:
    >>> from study.experiment import parse_config
    >>> parse_config({"device": {"payload_kg": [5, 0]}}, "s.toml")
    Traceback (most recent call last):
    ...
    study.errors.ConfigError: s.toml [device]: key 'payload_kg': found [5, 0]; expected masses >= 0 kg, low <= high
"""

from __future__ import annotations

import math

from study.errors import ConfigError
from study.kinematics import N_JOINTS
from study.simulation import payload_range
from study.validation import is_number


def check_payload_keys(config, source: str) -> None:
    """Refuse a bad ``[truth] compliance`` or ``[device] payload_kg`` of a parsed config.

    Raises:
        ConfigError: not six finite compliances >= 0; not a mass or a [low, high] range >= 0.
    """
    compliance = config.truth.compliance
    if compliance is not None and not (
        len(compliance) == N_JOINTS
        and all(is_number(c) and math.isfinite(c) and c >= 0 for c in compliance)
    ):
        raise ConfigError(
            f"{source} [truth]: key 'compliance': expected {N_JOINTS} compliances >= 0 "
            f"(rad/Nm, joints 1 to {N_JOINTS}), found {compliance!r}"
        )
    payload = config.device.payload_kg
    if payload is not None:
        if isinstance(payload, list) and len(payload) != 2:
            raise ConfigError(
                f"{source} [device]: key 'payload_kg': expected a mass in kg or [low, high], "
                f"found {payload!r}"
            )
        payload_range(payload, f"{source} [device]: key 'payload_kg'")


def payload_span(config) -> tuple[float, float] | None:
    """``(low, high)``, kg, of the config's ``[device] payload_kg``; None: no payload."""
    payload = config.device.payload_kg
    return None if payload is None else payload_range(payload)
