"""``--model`` for a serial arm of any length: a named model, or ``auto`` by cross-validation.

The candidates are :data:`study.models.SERIAL_CANDIDATES` (registration, joint offsets,
the structural complete model, the complete model under Gaussian priors of several
scales). ``auto`` compares them on the training rows only, by repeated k-fold CV and
the one-SE rule (the default), or by AICc from one fit per candidate on every training
row (``rule="aicc"``, :mod:`study.calibration._information`): the prior's scale is
chosen there too, never on held-out rows.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from study.errors import IdentificationError
from study.models import SERIAL_CANDIDATES, SERIAL_MODELS, serial_model

#: Names of the D-H models' CLI choices and the serial model each stands for.
ALIASES = {"frame+tool": "registration", "theta+frame+tool": "offsets"}
SERIAL_CHOICES = (*SERIAL_MODELS, "auto")


def serial_model_for(
    robot: Any,
    measurements: Any,
    name: str,
    measurement_frame: str = "unknown",
    tool_point: str = "unknown",
    train: np.ndarray | None = None,
    seed: int = 0,
    repeats: int = 1,
    choose: Any = None,
    rule: str = "one_se",
) -> tuple[Any, dict[str, Any] | None]:
    """The serial model ``study calibrate --model NAME`` fits, and the CV choice if ``auto``.

    Args:
        robot: a :class:`study.kinematics.SerialRobot`.
        measurements: a :class:`study.measurements.Measurements`.
        name: one of :data:`SERIAL_CHOICES` (or ``frame+tool``, ``theta+frame+tool``).
        measurement_frame: ``"known"`` or ``"unknown"``.
        tool_point: ``"known"`` or ``"unknown"``.
        train: the training row indices (``auto`` chooses on these rows only).
        seed: seeds the folds of ``auto``'s cross-validation.
        repeats: its fold assignments averaged.
        choose: :func:`study.calibration.choose_model` (given by its caller, ``model_for``).
        rule: its selection rule (default ``"one_se"``; ``"aicc"``: AICc on the training rows).

    Returns:
        ``(model, choice)``; ``choice`` is None unless ``name == "auto"``.
    """
    name = ALIASES.get(name, name)
    rows = measurements if train is None else measurements.subset(train)
    if name in SERIAL_MODELS:  # built from the training rows only (the frame's start)
        return serial_model(robot, rows, name, measurement_frame, tool_point), None
    if name != "auto":
        raise IdentificationError(
            f"model {name!r}: expected one of {', '.join(SERIAL_CHOICES)} for the serial arm "
            f"{robot.name}"
        )
    candidates = {
        label: _with_frames(factory, measurement_frame, tool_point)
        for label, factory in SERIAL_CANDIDATES.items()
    }
    k = min(5, len(rows))
    choice = choose(robot, rows, candidates, k=k, seed=seed, rule=rule, repeats=repeats)
    return choice["factory"](robot, rows), choice


def _with_frames(factory: Any, measurement_frame: str, tool_point: str) -> Any:
    def build(robot: Any, measurements: Any) -> Any:
        return factory(
            robot, measurements, measurement_frame=measurement_frame, tool_point=tool_point
        )

    return build
