"""The one registry of calibration models: what ``--model`` names, by what the robot has.

Every arm is a :class:`~study.kinematics.Robot`; which models it gets follows from its
typed attributes, never from the file it came from. :func:`model_family` gives the
:class:`ModelFamily` of a robot:

- :data:`DH_FAMILY` where the robot has a six-row revolute D-H table (``robot.dh``): the
  typed D-H parameterizations (``dh``, ``complete``, :data:`~study.models.CANDIDATES`)
  and their compiled kernel, and where the links have inertias (the URs, the Z1) the
  ``dh`` and ``complete`` candidates with the joints' compliances under gravity
  (``NAME+compliance``, :func:`~study.models.with_compliance`);
- :data:`CHAIN_FAMILY` for any other chain (any length, prismatic joints, no D-H form):
  registration, joint offsets, the structural complete model, complete under priors,
  compliance where the links have inertias (:func:`~study.models.serial_candidates`), and
  the derived table's ``dh``.

How ``auto`` chooses among a family's candidates is not the family's: one rule for every
arm (:mod:`study.calibration._auto`).

Example:
    >>> from study import load_robot
    >>> ur5 = load_robot("ur5")
    >>> model_family(ur5).name, model_family(load_robot("tiago")).name
    ('dh', 'chain')
    >>> list(model_family(ur5).candidates(ur5, "known", "known"))
    ['dh', 'complete', 'dh+compliance', 'complete+compliance']
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import Any

from study.errors import IdentificationError
from study.kinematics import Robot

from ._candidates import (
    CANDIDATES,
    SERIAL_MODELS,
    build_model,
    serial_candidates,
    serial_model,
    with_compliance,
)
from ._protocol import KinematicModel

#: A factory of ``auto``: ``factory(robot, measurements) -> model``.
Factory = Callable[[Robot, Any], Any]


@dataclass(frozen=True)
class ModelFamily:
    """The models one kind of chain offers (module docstring).

    Attributes:
        name: ``"dh"`` or ``"chain"``.
        choices: the names ``--model`` accepts (``auto`` included).
        candidates: ``candidates(robot, frame, tool)``: ``auto``'s candidates, name ->
            factory, simplest first within each kind; both families' hold
            ``NAME+compliance`` where the links have inertias.
        aliases: other names of a choice (``frame+tool`` is a chain's ``registration``).
        compliance_stage: under a named single-stage rule (``--model-choice one_se_step``
            and the like), whether ``auto`` first chooses among the geometric candidates
            and then judges only the choice's ``+compliance`` beside it (the D-H family:
            one compliant fit, not one per geometric candidate); else every candidate
            at once.
    """

    name: str
    choices: tuple[str, ...]
    build: Callable[[Robot, Any, str, str, str], KinematicModel]
    candidates: Callable[[Robot, str, str], dict[str, Factory]]
    aliases: dict[str, str] = field(default_factory=dict)
    compliance_stage: bool = False


def _dh_build(robot: Robot, rows: Any, name: str, frame: str, tool: str) -> KinematicModel:
    if name in ("dh", "complete"):
        return build_model(robot, rows, name, frame, tool)
    if name in CANDIDATES:
        return CANDIDATES[name](robot, rows)
    raise IdentificationError(f"model {name!r}: expected one of {', '.join(DH_FAMILY.choices)}")


def _with_frames(factory: Any, frame: str, tool: str) -> Factory:
    """``factory`` with the measurement frame and the tool point as given."""

    def build(robot: Robot, measurements: Any) -> Any:
        return factory(robot, measurements, measurement_frame=frame, tool_point=tool)

    return build


def _dh_candidates(robot: Robot, frame: str, tool: str) -> dict[str, Factory]:
    """The geometric candidates, then (inertias only) ``dh`` and ``complete`` with compliance."""
    if frame == "unknown":
        return with_compliance(robot, CANDIDATES)
    geometric = {
        kind: _with_frames(partial(build_model, kind=kind), frame, tool)
        for kind in ("dh", "complete")
    }
    return with_compliance(robot, geometric)


def _chain_build(robot: Robot, rows: Any, name: str, frame: str, tool: str) -> KinematicModel:
    name = CHAIN_FAMILY.aliases.get(name, name)
    if name in SERIAL_MODELS:  # built from the training rows only (the frame's start)
        return serial_model(robot, rows, name, frame, tool)
    raise IdentificationError(
        f"model {name!r}: expected one of {', '.join(CHAIN_FAMILY.choices)} for the serial arm "
        f"{robot.name}"
    )


def _chain_candidates(robot: Robot, frame: str, tool: str) -> dict[str, Factory]:
    return {
        label: _with_frames(factory, frame, tool)
        for label, factory in serial_candidates(robot).items()
    }


DH_FAMILY = ModelFamily(
    "dh",
    ("dh", "complete", "frame+tool", "theta+frame+tool", "auto"),
    _dh_build,
    _dh_candidates,
    compliance_stage=True,
)
CHAIN_FAMILY = ModelFamily(
    "chain",
    (*SERIAL_MODELS, "auto"),
    _chain_build,
    _chain_candidates,
    {"frame+tool": "registration", "theta+frame+tool": "offsets"},
)


def model_family(robot: Robot) -> ModelFamily:
    """The family of ``robot``'s models: by its typed D-H table (module docstring)."""
    return CHAIN_FAMILY if robot.dh is None else DH_FAMILY
