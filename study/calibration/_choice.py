"""``--model``: the model ``study calibrate`` fits, named or chosen by ``auto`` on the training rows.

One path for every arm. :func:`study.models.model_family` says which models the robot
has (by its typed D-H table, not by its file); a named model is built from the training
rows only (an unknown frame's Kabsch start), and ``auto`` compares the family's candidates
on those rows, never on held-out ones, by one rule for every arm (:data:`DEFAULT_RULE`,
``"staged"``, :mod:`study.calibration._auto`: the geometry, then compliance, harmonics
and drift, then the residual map, each stage by one-SE on one-step 5-fold CV), or by
the single-stage rule asked (:data:`study.calibration.RULES`: ``one_se_step``,
``one_se``, ``aicc``, ``gcv``; where the links have inertias a D-H arm's geometric choice
G is then judged by the same rule against G+compliance,
:func:`study.calibration._auto.compliance_choice`). ``aicc`` was the chain family's
default until the one rule, chosen after consulting the TIAGo's validation file: it
stays a named choice, not a default.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from study.kinematics import Robot
from study.models import CHAIN_FAMILY, DH_FAMILY, KinematicModel, model_family

from ._auto import AUTO_RULE, STAGED, compliance_choice, staged_choice
from ._selection import choose_model

if TYPE_CHECKING:
    from study.measurements import Measurements

#: What ``study calibrate --model`` takes for a robot with a six-row D-H table.
MODEL_CHOICES = DH_FAMILY.choices
#: ... and for any other chain.
SERIAL_CHOICES = CHAIN_FAMILY.choices
#: How ``auto`` chooses by default, for every arm (see the module docstring).
DEFAULT_RULE = STAGED


def model_for(
    robot: Robot,
    measurements: Measurements,
    name: str,
    measurement_frame: str = "known",
    tool_point: str = "known",
    train: np.ndarray | None = None,
    seed: int = 0,
    repeats: int = 1,
    rule: str | None = None,
) -> tuple[KinematicModel, dict[str, Any] | None]:
    """The model ``study calibrate --model NAME`` fits, and the choice if ``auto``.

    Args:
        robot: a :class:`study.kinematics.Robot`.
        measurements: a :class:`study.measurements.Measurements`.
        name: one of the family's choices (:data:`MODEL_CHOICES` or :data:`SERIAL_CHOICES`).
            ``frame+tool`` and ``theta+frame+tool`` imply an unknown measurement frame
            and tool point for the D-H models.
        measurement_frame: ``"known"`` or ``"unknown"``.
        tool_point: ``"known"`` or ``"unknown"``.
        train: the training row indices: the model is built from these rows only, and
            ``auto`` chooses on them; None: all rows.
        seed: seeds the folds of ``auto``'s cross-validation.
        repeats: its fold assignments averaged.
        rule: how ``auto`` chooses (:data:`study.calibration.RULES` or ``"staged"``);
            None: :data:`DEFAULT_RULE`.

    Returns:
        ``(model, choice)``; ``choice`` is None unless ``name == "auto"``.

    Raises:
        IdentificationError: ``name`` is not one of the family's choices.
    """
    family = model_family(robot)
    rows = measurements if train is None else measurements.subset(train)
    if name != "auto":
        return family.build(robot, rows, name, measurement_frame, tool_point), None
    candidates = family.candidates(robot, measurement_frame, tool_point)
    rule, k = DEFAULT_RULE if rule is None else rule, min(5, len(rows))
    if rule == STAGED:
        options = {"k": k, "seed": seed, "rule": AUTO_RULE, "repeats": repeats}
        choice = staged_choice(robot, rows, candidates, choose_model, **options)
    elif family.compliance_stage:
        options = {"k": k, "seed": seed, "rule": rule, "repeats": repeats}
        choice = compliance_choice(robot, rows, candidates, choose_model, **options)
    else:
        choice = choose_model(robot, rows, candidates, k=k, seed=seed, rule=rule, repeats=repeats)
    return choice["factory"](robot, rows), choice
