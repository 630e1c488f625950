"""``--drift temperature|time``: calibrate's drift term, and the value predict and compensate need.

``calibrate --drift temperature`` wraps the model in a :class:`study.models.DriftModel`
(a thermal expansion α of every length, 1/K, about the training rows' mean temperature);
``--drift time`` a velocity of the measured point, m/s. ``predict`` reads the drift
variable from its file's column, or from ``--temperature-c`` / ``--time-s`` (which
override the column: a file read at one known temperature); ``compensate`` needs the
option. Without either the command stops with one line (docs/errors.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from typing import Any

import numpy as np

#: predict's and compensate's option -> (the measurements' column, its unit).
VALUE_OPTIONS = {"temperature_c": "deg C", "time_s": "s"}


def add_drift(p: argparse.ArgumentParser) -> None:
    """``calibrate``'s ``--drift``."""
    p.add_argument(
        "--drift",
        choices=("temperature", "time"),
        help="also fit a drift with the file's temperature_c column (a thermal expansion of "
        "every length, 1/K, about the training rows' mean temperature) or its time_s column "
        "(a velocity of the measured point, m/s); predict and compensate then need the value",
    )


def add_drift_values(p: argparse.ArgumentParser) -> None:
    """``predict``'s and ``compensate``'s ``--temperature-c`` and ``--time-s``."""
    for variable, unit in VALUE_OPTIONS.items():
        p.add_argument(
            f"--{variable.replace('_', '-')}",
            type=float,
            help=f"the {variable} ({unit}) for a calibration with --drift: predict uses it for "
            "every row (instead of the file's column), compensate at the target",
        )


def drift_wrap(args: argparse.Namespace, measurements: Any):
    """``(model, rows) -> DriftModel`` for ``--drift`` (checking the column now), or None.

    Raises:
        MeasurementError: the file has no such column (one line, naming the file).
    """
    if not getattr(args, "drift", None):
        return None
    from study.models import DRIFT_OPTIONS, DriftModel, drift_column

    variable = DRIFT_OPTIONS[args.drift]
    drift_column(measurements, variable)  # before any fit

    def wrap(model, rows):
        return model if isinstance(model, DriftModel) else DriftModel.on_rows(model, variable, rows)

    return wrap


def drifting(factory, drift):
    """A model factory whose models drift (the reference: each call's rows' mean)."""
    return lambda robot, measurements: drift(factory(robot, measurements), measurements)


def with_values(args: argparse.Namespace, model, measurements):
    """The measurements with ``--temperature-c`` / ``--time-s`` in their column (if given)."""
    from study.models import DriftModel

    if not isinstance(model, DriftModel):
        return measurements
    value = getattr(args, model.variable, None)
    if value is None:
        return measurements
    return dataclasses.replace(measurements, **{model.variable: np.full(len(measurements), value)})


def compensate_value(args: argparse.Namespace, model) -> float | None:
    """The drift variable at the target for ``compensate`` (None: no drift model).

    Raises:
        CompensationError: a drift model and no value given.
    """
    from study.models import DriftModel

    if not isinstance(model, DriftModel):
        return None
    value = getattr(args, model.variable, None)
    if value is None or not math.isfinite(value):
        from study.errors import CompensationError

        option = f"--{model.variable.replace('_', '-')}"
        raise CompensationError(
            f"{args.calibration}: the calibration drifts with {model.variable} (reference "
            f"{model.reference:g} {VALUE_OPTIONS[model.variable]}); expected {option} VALUE, "
            "the value at which the arm is to reach the target"
        )
    return float(value)


def drift_section(result) -> dict[str, Any] | None:
    """The fitted drift for ``report.json`` (``drift``), or None without one."""
    from study.models import DriftModel

    model = result.model
    if not isinstance(model, DriftModel):
        return None
    index = range(model.n_base, model.n)
    return {
        "variable": model.variable,
        "reference": model.reference,
        "parameters": [
            {
                "name": model.names[i],
                "unit": model.units[i],
                "value": float(result.x[i]),
                "std": float(result.std[i]) if math.isfinite(result.std[i]) else None,
            }
            for i in index
        ],
        "meaning": (
            "an apparent expansion of every arm length per kelvin about the base origin: the "
            "arm's, the measuring device's scale and the air's refractive index confounded "
            "(docs/method.md)"
            if model.variable == "temperature_c"
            else "a velocity of the measured point in the device's frame (the device or "
            "the base creeping, the arm warming up), not separated (docs/method.md)"
        ),
    }


def drift_lines(report: dict) -> list[str]:
    """The printed line of the fitted drift."""
    drift = report.get("drift")
    if not drift:
        return []
    parts = [
        f"{p['name']} {p['value']:.3g}"
        + (f" ± {p['std']:.2g}" if p["std"] is not None else "")
        + f" {p['unit']}"
        for p in drift["parameters"]
    ]
    unit = VALUE_OPTIONS[drift["variable"]]
    return [
        f"  drift with {drift['variable']} (about {drift['reference']:.4g} {unit}): "
        + ", ".join(parts)
    ]
