"""One builder of :class:`CalibrationSettings` from named options: the config's and the CLI's.

A study config's ``[calibration]`` and ``[ga]`` sections and ``study calibrate``'s
options name the same settings with the same words (``prior_length_mm`` is
``--prior-length-mm``); :func:`calibration_settings_from` turns either into the
settings, so the two paths cannot drift apart.

Example:
    >>> settings = calibration_settings_from(
    ...     {"method": "lm", "prior_length_mm": 0.5, "seed": 3}, {"population": 50}
    ... )
    >>> settings.method, settings.prior_length_mm, settings.ga.population, settings.ga.seed
    ('lm', 0.5, 50, 3)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ._ga import GASettings
from ._settings import CalibrationSettings

#: The options that are :class:`CalibrationSettings` fields (``ga`` aside).
CALIBRATION_KEYS = (
    "method",
    "fitness",
    "prior_length_mm",
    "prior_angle_deg",
    "ga_poses",
    "loss",
    "holdout",
    "orientation_weight_mm_per_deg",
    "seed",
)
#: The options of the GA (:class:`GASettings` fields); its seed is the settings' ``seed``.
GA_KEYS = (
    "population",
    "generations",
    "threshold",
    "crossover_probability",
    "mutation_probability",
    "tournament",
    "eta",
    "bound",
    "elite",
)
#: ``[calibration]`` keys that choose the models fitted, not how each is fitted: left aside.
MODEL_KEYS = ("model", "compare_models", "compliance")


def calibration_settings_from(
    options: Mapping[str, object], ga: Mapping[str, object] | None = None
) -> CalibrationSettings:
    """The settings named by ``options`` and ``ga``; a setting not named keeps its default.

    Args:
        options: values of :data:`CALIBRATION_KEYS` (the ``[calibration]`` section
            with ``seed``, or the CLI's options); :data:`MODEL_KEYS` are ignored.
        ga: values of :data:`GA_KEYS` (the ``[ga]`` section); the GA's seed is
            ``options["seed"]``.

    Returns:
        The :class:`CalibrationSettings`.

    Raises:
        ValueError: a key that is not a setting, or a value the settings refuse.
    """
    ga_options: dict[str, Any] = dict(ga or {})
    unknown = sorted(set(options) - set(CALIBRATION_KEYS) - set(MODEL_KEYS))
    unknown += sorted(f"ga.{k}" for k in set(ga_options) - set(GA_KEYS))
    if unknown:
        raise ValueError(f"not calibration settings: {', '.join(unknown)}")
    chosen: dict[str, Any] = {k: options[k] for k in CALIBRATION_KEYS if k in options}
    seed = chosen.get("seed", CalibrationSettings.seed)
    return CalibrationSettings(**chosen, ga=GASettings(**ga_options, seed=seed))
