"""``--model``: the model ``study calibrate`` fits, named or chosen by ``auto`` on the training rows.

One path for every arm. :func:`study.models.model_family` says which models the robot
has (by its typed D-H table, not by its file); a named model is built from the training
rows only (an unknown frame's Kabsch start), and ``auto`` compares the family's candidates
on those rows, never on held-out ones, by the family's rule
(:attr:`study.models.ModelFamily.rule`: 5-fold CV and the one-SE rule for the D-H models,
each fold's fit one Gauss-Newton step from the candidate's fit on every training row,
:mod:`study.calibration._fastcv`, ``one_se_step``: ``one_se`` refits the folds, the same
rule at 15 fits a candidate instead of one; where the links have inertias, the geometric
choice G is then judged by the same rule against G+compliance,
:func:`study.calibration._auto.compliance_choice`; AICc,
:mod:`study.calibration._information`, chosen after consulting the TIAGo's
validation file, for any other chain's) or by the one asked: ``"staged"`` is the one
staged rule of every arm (:mod:`study.calibration._auto`: geometry, then compliance and
harmonics, then the residual map, each by :data:`study.calibration.AUTO_RULE`), opt-in
until it is fast at real-data scale.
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
#: How ``auto`` chooses a chain's model by default (see the module docstring).
SERIAL_RULE = CHAIN_FAMILY.rule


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
            None: the family's default.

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
    rule, k = family.rule if rule is None else rule, min(5, len(rows))
    if rule == STAGED:
        options = {"k": k, "seed": seed, "rule": AUTO_RULE, "repeats": repeats}
        choice = staged_choice(robot, rows, candidates, choose_model, **options)
    elif family.compliance_stage:
        options = {"k": k, "seed": seed, "rule": rule, "repeats": repeats}
        choice = compliance_choice(robot, rows, candidates, choose_model, **options)
    else:
        choice = choose_model(robot, rows, candidates, k=k, seed=seed, rule=rule, repeats=repeats)
    return choice["factory"](robot, rows), choice
