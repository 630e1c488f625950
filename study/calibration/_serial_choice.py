"""``--model`` for a serial arm of any length: a named model, or ``auto`` on the training rows.

The candidates are :func:`study.models.serial_candidates`: registration, joint offsets,
the structural complete model, the complete model under Gaussian priors of several
scales, and (when the URDF has inertias) each complete model with the compliances of
the joints gravity loads. ``auto`` compares them on the training rows only; the
prior's scale and the compliance are chosen there too, never on held-out rows.

The rule, by default :data:`SERIAL_RULE`, is the one staged rule of every arm
(:mod:`study.calibration._auto`, docs/method.md); ``"aicc"`` (one fit per candidate,
:mod:`study.calibration._information`: the former default, chosen after consulting the
TIAGo's validation file), ``"one_se"`` (k-fold CV) and ``"gcv"`` stay available.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from study.errors import IdentificationError
from study.models import SERIAL_MODELS, serial_candidates, serial_model

from ._auto import AUTO_RULE, STAGED, staged_choice

#: How ``auto`` chooses a serial arm's model by default (see the module docstring).
SERIAL_RULE = STAGED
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
    rule: str | None = None,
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
        rule: its selection rule (None: :data:`SERIAL_RULE`).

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
        for label, factory in serial_candidates(robot).items()
    }
    rule, k = SERIAL_RULE if rule is None else rule, min(5, len(rows))
    if rule == STAGED:
        options = {"k": k, "seed": seed, "rule": AUTO_RULE, "repeats": repeats}
        choice = staged_choice(robot, rows, candidates, choose, **options)
    else:
        choice = choose(robot, rows, candidates, k=k, seed=seed, rule=rule, repeats=repeats)
    return choice["factory"](robot, rows), choice


def _with_frames(factory: Any, measurement_frame: str, tool_point: str) -> Any:
    def build(robot: Any, measurements: Any) -> Any:
        return factory(
            robot, measurements, measurement_frame=measurement_frame, tool_point=tool_point
        )

    return build
